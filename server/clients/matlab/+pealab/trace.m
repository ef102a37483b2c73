function [tr, info] = trace(url, id, channels, varargin)
%PEALAB.TRACE  A run's trace as a struct of column vectors: tr.t, tr.xd, tr.x, tr.u ...
%   TR = pealab.trace(URL, ID) reads every channel; pealab.trace(URL, ID, {'xd', 'x'}) those
%   (t always). [TR, INFO] = ... also returns INFO.channels (cellstr), INFO.units (struct,
%   um / V / s), INFO.decimated. A non-finite sample reads NaN.
%   Options: 'from', 'to' (run time, s), 'max_points' (min/max decimation), 'token'.
  if nargin < 3, channels = {}; end
  if ischar(channels), channels = strsplit(channels, ','); end
  opts = pealab.internal.options(varargin, struct('from', [], 'to', [], 'max_points', [], 'token', getenv('PEALAB_TOKEN')));
  answer = pealab.request(url, 'GET', sprintf('/api/runs/%d/trace', id), [], 'token', opts.token, ...
                          'query', {'channels', channels, 'from', opts.from, 'to', opts.to, 'max_points', opts.max_points});
  names = answer.channels;
  if ischar(names), names = {names}; end
  tr = struct();
  cols = answer.columns;
  for k = 1:numel(names)
    field = matlab_field(names{k});
    v = cols.(field);
    if iscell(v)  % a column of nulls only decodes as a cell
      v = nan(numel(v), 1);
    end
    tr.(field) = double(v(:));
  end
  if nargout > 1
    info = struct('id', answer.id, 'channels', {names(:)'}, 'decimated', logical(answer.decimated), 'units', struct());
    try
      schema = pealab.request(url, 'GET', '/api/schema', [], 'token', opts.token);
      sig = schema.channels;
      if iscell(sig), sig = [sig{:}]; end
      for k = 1:numel(names)
        hit = find(strcmp({sig.name}, names{k}), 1);
        u = '';
        if ~isempty(hit), u = sig(hit).unit; end
        info.units.(matlab_field(names{k})) = u;
      end
    catch
    end
  end
end

function f = matlab_field(name)
% jsondecode's field name for a JSON key (what matlab.lang.makeValidName does for ours).
  f = regexprep(name, '[^A-Za-z0-9_]', '_');
  if isempty(f) || ~isletter(f(1)), f = ['x' f]; end
end
