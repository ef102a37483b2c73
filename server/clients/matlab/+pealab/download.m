function file = download(url, id, file, varargin)
%PEALAB.DOWNLOAD  Save a run's trace as a file (what websave would do): .mat, .csv.
%   pealab.download(URL, ID, 'run12.mat') writes the MATLAB v5 file (one column per channel
%   and a struct 'pealab': run_id, name, channels (cellstr), units, metrics (with
%   metrics.diagnostics), config_json); 'format' ('mat' | 'mat73' | 'csv', default from the
%   file's extension), 'channels' ({'xd', 'x'}), 'token'.
  [~, ~, ext] = fileparts(file);
  fmt = 'mat';
  if strcmpi(ext, '.csv'), fmt = 'csv'; end
  opts = pealab.internal.options(varargin, struct('format', fmt, 'channels', {{}}, 'token', getenv('PEALAB_TOKEN')));
  path = sprintf('/api/runs/%d/trace', id);
  q = pealab.internal.query({'format', opts.format, 'channels', opts.channels});
  u = url;
  while ~isempty(u) && u(end) == '/', u = u(1:end-1); end
  tmp = [file '.part'];
  try
    status = pealab.internal.http('GET', [u path q], [], opts.token, tmp);
  catch err
    if exist(tmp, 'file'), delete(tmp); end
    rethrow(err);
  end
  if status >= 400
    text = fileread(tmp);
    delete(tmp);
    pealab.internal.decode(status, text, 'GET', path);
  end
  movefile(tmp, file, 'f');
end
