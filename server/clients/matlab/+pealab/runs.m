function list = runs(url, varargin)
%PEALAB.RUNS  Stored runs matching filters, newest first, as a struct array of summaries.
%   L = pealab.runs(URL) lists every stored run; pealab.runs(URL, 'controller', 'pid_dob',
%   'status', 'completed', 'q', 'sine', 'tag', 'lab1', 'where', 'metrics.e_rms<0.01',
%   'sort', '-e_rms', 'limit', 20) filters as GET /api/runs does. 'token' as elsewhere.
%   L(k).id, L(k).name, L(k).status, L(k).metrics.e_rms ...
  if mod(numel(varargin), 2) ~= 0, error('pealab:options', 'filters come as name/value pairs'); end
  token = getenv('PEALAB_TOKEN');
  limit = Inf;
  query = {};
  for k = 1:2:numel(varargin)
    switch lower(varargin{k})
      case 'token', token = varargin{k + 1};
      case 'limit', limit = varargin{k + 1};
      otherwise, query(end+1:end+2) = {varargin{k}, varargin{k + 1}};
    end
  end
  list = {};
  while numel(list) < limit
    page = min(500, limit - numel(list));
    answer = pealab.request(url, 'GET', '/api/runs', [], 'token', token, 'query', [query, {'limit', page, 'offset', numel(list)}]);
    batch = answer.runs;
    if isempty(batch), break; end
    if isstruct(batch), batch = num2cell(batch); end
    list = [list; batch(:)]; %#ok<AGROW>
    if numel(list) >= answer.total, break; end
  end
  % One struct array when every summary has the same fields (the usual case), else a cell array.
  try
    list = [list{:}]';
  catch
  end
  if isempty(list), list = struct([]); end
end
