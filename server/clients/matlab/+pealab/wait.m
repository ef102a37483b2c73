function run = wait(url, id, varargin)
%PEALAB.WAIT  Wait until run ID has ended; return it (GET /api/runs/{id}) as a struct.
%   Options: 'progress' (true), 'token'.
  opts = pealab.internal.options(varargin, struct('progress', true, 'token', getenv('PEALAB_TOKEN')));
  ended = {'completed', 'diverged', 'stopped', 'failed', 'interrupted', 'faulted'};
  delay = 0.02;
  shown = -1;
  while true
    run = pealab.get_run(url, id, 'token', opts.token);
    if any(strcmp(run.status, ended))
      if opts.progress
        reason = '';
        if isfield(run, 'reason') && ischar(run.reason) && ~isempty(run.reason), reason = [': ' run.reason]; end
        fprintf(2, 'run %d: %s%s\n', id, run.status, reason);
      end
      return;
    end
    p = 0;
    if isfield(run, 'progress') && isnumeric(run.progress) && ~isempty(run.progress), p = run.progress; end
    if opts.progress && floor(p * 10) > shown
      shown = floor(p * 10);
      fprintf(2, 'run %d: %3.0f%% %s\n', id, 100 * p, run.status);
    end
    pause(delay);
    delay = min(delay * 1.6, 0.5);
  end
end
