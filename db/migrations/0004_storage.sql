-- 0004: trace blobs compressed in blocks with checksums (db/trace_codec.hpp: encoding
-- 'zstd-poly-shuffle-64k'; older rows stay 'f64le' and are still read), and a per-run count of
-- the events that were not stored (at most RunStore::Options::max_events of each run are).
ALTER TABLE traces ADD COLUMN checksum INTEGER;  -- XXH64 of the blob's block table; NULL for 'f64le'
ALTER TABLE runs ADD COLUMN events_dropped INTEGER NOT NULL DEFAULT 0;
