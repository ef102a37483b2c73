function r = run(url, experiment, varargin)
%PEALAB.RUN  Start a run on a pealab server, wait for it, return the stored run as a struct.
%   R = pealab.run(URL, EXPERIMENT) posts EXPERIMENT to URL/api/runs and waits until the run
%   has ended; R is GET /api/runs/{id}: R.status, R.metrics.e_rms (um), R.reason, R.config...
%   EXPERIMENT is a struct, JSON text, the name of a JSON file, or a preset id ('sine_1hz').
%   Options: 'wait' (true; false returns {id, status} at once), 'progress' (true: a line per
%   tenth on stderr), 'pace' ('fast' | 'realtime'), 'token' (default getenv('PEALAB_TOKEN')).
%   A run that diverged, stopped, failed or faulted is returned, not raised: check R.status.
%   Server errors raise 'pealab:httpNNN' with the server's message and field.
%
%   r = pealab.run('http://127.0.0.1:8080', 'sine_1hz');
%   fprintf('%s e_rms %.2f nm\n', r.status, r.metrics.e_rms * 1e3);
  opts = pealab.internal.options(varargin, struct('wait', true, 'progress', true, 'pace', '', 'token', getenv('PEALAB_TOKEN')));
  body = experiment_json(url, experiment, opts.token);
  if ~isempty(opts.pace)
    body = [body(1:end-1) ',"pace":' jsonencode(opts.pace) '}'];
  end
  created = pealab.request(url, 'POST', '/api/runs', body, 'token', opts.token);
  if ~opts.wait
    r = created;
    return;
  end
  r = pealab.wait(url, created.id, 'progress', opts.progress, 'token', opts.token);
  if isfield(created, 'warnings'), r.warnings = created.warnings; end
end

function body = experiment_json(url, experiment, token)
  if isstruct(experiment) || isa(experiment, 'containers.Map')
    body = jsonencode(experiment);
  elseif ischar(experiment) && ~isempty(experiment) && any(experiment(1) == '{[')
    body = experiment;
  elseif ischar(experiment) && exist(experiment, 'file') == 2
    body = fileread(experiment);
  elseif ischar(experiment)
    presets = pealab.request(url, 'GET', '/api/presets', [], 'token', token);
    ids = arrayfun(@(p) p.id, presets, 'UniformOutput', false);
    k = find(strcmp(ids, experiment), 1);
    if isempty(k)
      error('pealab:experiment', 'no experiment file and no preset named ''%s'' (presets: %s)', experiment, strjoin(ids', ', '));
    end
    body = jsonencode(presets(k).experiment);
  else
    error('pealab:experiment', 'experiment: expected a struct, JSON text, a file name or a preset id');
  end
  body = strtrim(body);
  if isempty(body) || body(1) ~= '{' || body(end) ~= '}'
    error('pealab:experiment', 'experiment: expected a JSON object');
  end
end
