function answer = decode(status, text, method, path)
% The decoded JSON of an answer; a status >= 400 raises 'pealab:httpNNN' with the server's
% message and field (pealab.last_error() returns them).
  answer = [];
  if status >= 400
    info = struct('status', status, 'message', '', 'field', '', 'body', [], 'method', method, 'path', path);
    try
      info.body = jsondecode(text);
    catch
      info.body = struct('error', text);
    end
    if isstruct(info.body) && isfield(info.body, 'error'), info.message = info.body.error; end
    if isstruct(info.body) && isfield(info.body, 'field'), info.field = info.body.field; end
    if isempty(info.message), info.message = sprintf('HTTP %d', status); end
    pealab.last_error(info);
    where = '';
    if ~isempty(info.field), where = sprintf(' [field %s]', info.field); end
    error(sprintf('pealab:http%d', status), '%s %s: %d %s%s', method, path, status, info.message, where);
  end
  if ~isempty(strtrim(text))
    answer = jsondecode(text);
  end
end
