function answer = request(url, method, path, body, varargin)
%PEALAB.REQUEST  One call of the pealab REST API; the answer's JSON decoded.
%   A = pealab.request(URL, METHOD, PATH) sends METHOD ('GET', 'POST', 'PATCH', 'DELETE') to
%   URL/PATH and returns the decoded JSON answer ([] for an empty one).
%   A = pealab.request(URL, METHOD, PATH, BODY) sends BODY as JSON: a struct, a
%   containers.Map (for keys with dots, e.g. 'reference.frequency') or JSON text (char).
%   Options: 'token', T (default getenv('PEALAB_TOKEN')), 'query', {'name', value, ...}.
%
%   A status >= 400 raises an error with identifier 'pealab:httpNNN' whose message is the
%   server's, with the field it named; pealab.last_error() returns all of it as a struct.
%   The call goes through curl (Octave's webwrite sends an empty body for JSON text and loses a
%   404's JSON error; curl is on PATH on Linux, macOS and Windows 10 and later).
  if nargin < 4, body = []; end
  opts = pealab.internal.options(varargin, struct('token', getenv('PEALAB_TOKEN'), 'query', {{}}));
  [status, text] = pealab.internal.http(method, [strip_slash(url) path pealab.internal.query(opts.query)], body, opts.token, '');
  answer = pealab.internal.decode(status, text, method, path);
end

function s = strip_slash(url)
  s = url;
  while ~isempty(s) && s(end) == '/'
    s = s(1:end-1);
  end
end
