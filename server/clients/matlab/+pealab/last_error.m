function info = last_error(new)
%PEALAB.LAST_ERROR  The last error answer of the server, as a struct.
%   E = pealab.last_error() returns struct('status', 400, 'message', '...', 'field', 'kp',
%   'body', <the decoded JSON error>, 'method', 'POST', 'path', '/api/runs') of the last
%   request the server refused ([] before any).
  persistent last
  if nargin > 0
    last = new;
  end
  info = last;
end
