function pealab_client_test(url, token_url, token)
% The +pealab package against a live server (URL), and one with a token (TOKEN_URL, TOKEN).
% Every check is an assert; the driver (octave_client_test.py) fails on any error.
  small = '{"name": "octave sine", "duration": 0.5, "settle": 0.1, "reference": {"type": "sine", "amplitude": 2, "frequency": 2, "offset": 5}, "controller": {"type": "pid_dob"}}';

  % run: JSON text, a struct, a preset id; waits and returns the stored run.
  r = pealab.run(url, small, 'progress', false);
  assert(strcmp(r.status, 'completed'));
  assert(r.metrics.e_rms > 0);
  assert(strcmp(r.config.controller.type, 'pid_dob'));
  assert(isempty(r.reason));
  e = struct('name', 'from a struct', 'duration', 0.5, 'controller', struct('type', 'open_loop'));
  r2 = pealab.run(url, e, 'progress', false);
  assert(strcmp(r2.name, 'from a struct') && strcmp(r2.controller, 'open_loop'));
  r3 = pealab.run(url, 'sine_2hz', 'progress', false);
  assert(strcmp(r3.scenario, 'sine_2hz'));
  ok('run');

  % trace: a struct of column vectors.
  [tr, info] = pealab.trace(url, r.id);
  assert(isequal(info.channels, r.channels'));
  assert(iscolumn(tr.x) && numel(tr.x) == r.samples);
  assert(max(abs(tr.e - (tr.x - tr.xd))) < 1e-12);
  assert(strcmp(info.units.x, 'um') && strcmp(info.units.t, 's'));
  part = pealab.trace(url, r.id, {'x'}, 'from', 0.2, 'to', 0.3);
  assert(isequal(sort(fieldnames(part)), {'t'; 'x'}));
  assert(numel(part.t) == 501 && min(part.t) >= 0.2 - 1e-9 && max(part.t) <= 0.3 + 1e-9);
  dec = pealab.trace(url, r.id, 'x', 'max_points', 100);
  assert(numel(dec.t) <= 100 && max(dec.x) == max(tr.x));
  ok('trace');

  % Server errors keep their message and field (Octave's webwrite lost both).
  try
    pealab.run(url, strrep(small, '"type": "pid_dob"', '"type": "pid_dob", "params": {"kp": -1}'), 'progress', false);
    error('no error raised');
  catch err
    assert(strcmp(err.identifier, 'pealab:http400'), err.identifier);
    assert(~isempty(strfind(err.message, 'out of range')), err.message);
    le = pealab.last_error();
    assert(le.status == 400 && strcmp(le.field, 'controller.params.kp'));
  end
  try
    pealab.get_run(url, 987654);
    error('no error raised');
  catch err
    assert(strcmp(err.identifier, 'pealab:http404'), err.identifier);
    assert(~isempty(strfind(err.message, 'no run 987654')), err.message);
  end
  try
    pealab.trace(url, r.id, {'nope'});
    error('no error raised');
  catch err
    le = pealab.last_error();
    assert(le.status == 400 && strcmp(le.field, 'channels'), err.message);
  end
  try
    pealab.run('http://127.0.0.1:9', small, 'progress', false);
    error('no error raised');
  catch err
    assert(strcmp(err.identifier, 'pealab:unreachable'), err.identifier);
  end
  try
    pealab.run(url, small, 'nonsense', 1);
    error('no error raised');
  catch err
    assert(strcmp(err.identifier, 'pealab:options') && ~isempty(strfind(err.message, 'nonsense')));
  end
  ok('errors');

  % runs: filters as GET /api/runs, a struct array.
  L = pealab.runs(url, 'controller', 'pid_dob');
  assert(isstruct(L) && numel(L) >= 1 && all(strcmp({L.controller}, 'pid_dob')));
  L2 = pealab.runs(url, 'limit', 2);
  assert(numel(L2) == 2 && L2(1).id > L2(2).id);
  ok('runs');

  % update: tags and a note (PATCH /api/runs/{id}); the tag and a metric then filter the list.
  u = pealab.update(url, r.id, 'tags', {'octave', 'lab b', 'octave'}, 'note', 'from octave');
  assert(isequal(u.tags(:)', {'lab b', 'octave'}) && strcmp(u.note, 'from octave'));
  T = pealab.runs(url, 'tag', 'octave', 'where', 'metrics.e_rms>0');
  assert(numel(T) == 1 && T(1).id == r.id);
  u = pealab.update(url, r.id, 'tags', {});
  assert(isempty(u.tags) && strcmp(u.note, 'from octave'));
  assert(isempty(pealab.runs(url, 'tag', 'octave')));
  try
    pealab.update(url, r.id, 'tags', {repmat('x', 1, 65)});
    error('pealab:test', 'a 65-character tag was accepted');
  catch err
    assert(strcmp(err.identifier, 'pealab:http400'));
    le = pealab.last_error();
    assert(strcmp(le.field, 'tags[0]'));
  end
  ok('update');

  % study: waits, one entry per point.
  s = pealab.study(url, ['{"name": "octave sweep", "base": ' small ', "grid": {"reference.frequency": [1, 2, 5]}, "keep_traces": 0}'], 'progress', false);
  assert(strcmp(s.status, 'completed') && s.points == 3);
  f = arrayfun(@(p) p.point.reference_frequency, s.runs);
  assert(isequal(f(:)', [1 2 5]));
  assert(all(arrayfun(@(p) p.metrics.e_rms > 0, s.runs)));
  ok('study');

  % The exported .mat: channels a cellstr, metrics.diagnostics a struct (websave's stand-in).
  file = [tempname() '.mat'];
  pealab.download(url, r.id, file);
  m = load(file);
  delete(file);
  assert(iscellstr(m.pealab.channels) && isequal(m.pealab.channels(:)', r.channels(:)'));
  assert(isstruct(m.pealab.metrics.diagnostics));
  assert(iscell(m.pealab.metrics.diagnostics.warnings));
  assert(abs(m.pealab.metrics.e_rms - r.metrics.e_rms) < 1e-12);
  assert(abs(m.pealab.metrics.diagnostics.chatter_threshold - r.metrics.diagnostics.chatter_threshold) < 1e-12);
  assert(numel(m.x) == numel(tr.x) && max(abs(m.x - tr.x)) <= 1e-12 * max(abs(tr.x)));  % jsondecode may differ by an ulp
  try
    pealab.download(url, 987654, file);
    error('no error raised');
  catch err
    assert(strcmp(err.identifier, 'pealab:http404') && ~exist(file, 'file'));
  end
  ok('mat');

  % A token server: refused without, accepted with (option or PEALAB_TOKEN).
  try
    pealab.run(token_url, small, 'progress', false, 'token', '');
    error('no error raised');
  catch err
    assert(strcmp(err.identifier, 'pealab:http401'), err.identifier);
  end
  rt = pealab.run(token_url, small, 'progress', false, 'token', token);
  assert(strcmp(rt.status, 'completed'));
  setenv('PEALAB_TOKEN', token);
  rt = pealab.run(token_url, small, 'progress', false);
  assert(strcmp(rt.status, 'completed'));
  setenv('PEALAB_TOKEN', '');
  ok('token');
end

function ok(what)
  fprintf('ok %s\n', what);
end
