#pragma once
// The application side of one WebSocket, behind the session that owns the socket. The session
// (transport) owns the outgoing queue and its bounds, the shared byte budget, the timer and the
// pools; the stream decides what to say and when. Every Stream method runs on the session's
// strand, one at a time; a frame's builder runs on the frame pool, never on a network thread,
// and may use only what it captured.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>

#include "http/context.hpp"
#include "http/router.hpp"

namespace pealab::http {

/// What a queued message is, for the session's bounds: frames drop when a viewer is slower than
/// the data (the oldest first); a newer status replaces one still waiting; events drop beyond the
/// per-viewer limit of control messages; other messages never drop.
enum class MessageKind { kFrame, kMessage, kStatus, kEvent };

/// Serialises one frame, given its sequence number and the frames dropped so far. Runs on the
/// frame pool when the frame's turn to be written comes (so a slow viewer holds descriptors, not
/// serialised bytes).
using FrameBuilder = std::function<std::string(std::int64_t seq, std::int64_t dropped)>;

/// The session as a stream sees it. Call it only on the session's strand (from a Stream method,
/// an `offload` completion, or a function run through `poster()`).
class StreamSink {
 public:
  virtual ~StreamSink() = default;
  /// Queues a message of `kind`.
  virtual void send(std::string text, MessageKind kind = MessageKind::kMessage) = 0;
  /// Queues a frame already serialised (off the network thread); counted as a frame, never dropped.
  virtual void send_frame_text(std::string text) = 0;
  /// Queues a frame to be built when its turn comes; `estimate` is the bytes it will hold.
  virtual void send_frame(FrameBuilder build, std::size_t estimate) = 0;
  /// Sends {"type": "error", "status", "error"} and closes once everything queued is written.
  virtual void fail(unsigned status, const std::string& message) = 0;
  /// Closes once everything queued is written (the stream has said all it has to say).
  virtual void finish() = 0;
  /// Calls Stream::on_tick every SessionLimits::frame_period until finish(), fail() or close.
  virtual void start_ticks() = 0;
  /// Runs `work` on a pool (Lane::kLight: database; kHeavy: large answers), then `done` on the
  /// strand. False (nothing runs) when that pool is full. The session closes only after `done`.
  virtual bool offload(Lane lane, std::function<void()> work, std::function<void()> done) = 0;
  /// A function that runs a callback on the strand from any thread (it keeps the session alive).
  virtual std::function<void(std::function<void()>)> poster() = 0;
  /// Bytes the stream keeps outside the queue (a decimated replay's rows), against the budget
  /// shared by all viewers: false (nothing held) when they do not fit.
  virtual bool hold(std::size_t bytes) = 0;
  virtual void release(std::size_t bytes) = 0;
  /// Sequence number of the next frame (frames are numbered in the order they are built).
  virtual std::int64_t next_seq() = 0;
  /// Frames lost so far (slow viewer, budget): what frames, status and final messages report.
  virtual std::int64_t dropped() const = 0;
  /// Events lost so far (too many control messages waiting).
  virtual std::int64_t events_dropped() const = 0;
  /// Frames queued and not yet being written.
  virtual std::size_t frames_queued() const = 0;
  /// Nothing queued and nothing being written.
  virtual bool idle() const = 0;
  virtual const SessionLimits& limits() const = 0;
};

class Stream {
 public:
  virtual ~Stream() = default;
  /// Once, after the upgrade. `sink` outlives the stream.
  virtual void start(StreamSink& sink) = 0;
  /// Every frame period after start_ticks().
  virtual void on_tick() = 0;
  /// After each message written (the viewer's socket took it).
  virtual void on_drained() = 0;
  /// A text message from the viewer.
  virtual void on_message(const std::string& text) = 0;
  /// What the session's log line names ("run=12").
  virtual std::string describe() const = 0;
};

}  // namespace pealab::http
