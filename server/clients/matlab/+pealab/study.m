function st = study(url, spec, varargin)
%PEALAB.STUDY  Run a study (POST /api/studies), wait for it with progress, return it as a struct.
%   S = pealab.study(URL, SPEC): SPEC is JSON text, a JSON file name, a struct or a
%   containers.Map (grid axes are experiment paths with dots, 'reference.frequency': give those
%   as JSON text or a containers.Map). S.status, S.points, S.runs(k).point, S.runs(k).metrics...
%   Options: 'wait' (true), 'progress' (true), 'token'.
%
%   s = pealab.study(url, '{"name": "sweep", "base": {}, "grid": {"reference.frequency": [1, 2, 5]}}');
  opts = pealab.internal.options(varargin, struct('wait', true, 'progress', true, 'token', getenv('PEALAB_TOKEN')));
  if ischar(spec) && ~isempty(spec) && spec(1) ~= '{' && exist(spec, 'file') == 2
    spec = fileread(spec);
  end
  created = pealab.request(url, 'POST', '/api/studies', spec, 'token', opts.token);
  if ~opts.wait
    st = created;
    return;
  end
  ended = {'completed', 'completed_with_failures', 'stopped', 'interrupted', 'failed'};
  delay = 0.05;
  shown = -1;
  while true
    st = pealab.request(url, 'GET', sprintf('/api/studies/%d', created.id), [], 'token', opts.token);
    if any(strcmp(st.status, ended))
      if opts.progress, fprintf(2, 'study %d: %s, %d of %d points\n', created.id, st.status, st.done, st.points); end
      return;
    end
    if opts.progress && floor(st.progress * 10) > shown
      shown = floor(st.progress * 10);
      fprintf(2, 'study %d: %3.0f%% (%d of %d points)\n', created.id, 100 * st.progress, st.done, st.points);
    end
    pause(delay);
    delay = min(delay * 1.6, 1.0);
  end
end
