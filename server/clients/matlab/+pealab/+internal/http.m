function [status, text] = http(method, url, body, token, outfile)
% One HTTP request through curl, described in a private curl config file (no shell quoting of
% the URL, the body or the token; the token never appears on a command line).
% Returns the HTTP status and the answer's text (or '' when OUTFILE receives the bytes).
  persistent have_curl
  if isempty(have_curl)
    [st, ~] = system('curl --version');
    have_curl = (st == 0);
  end
  if ~have_curl
    error('pealab:nocurl', 'pealab needs curl on PATH (Octave''s webwrite cannot send a JSON body)');
  end
  cfg = private_tempfile();
  resp = outfile;
  if isempty(resp), resp = private_tempfile(); end
  files = {cfg};
  if isempty(outfile), files{end+1} = resp; end
  cleanup = onCleanup(@() delete_files(files));
  lines = {'silent', 'show-error', ['url = ' quote(url)], ['output = ' quote(resp)], ...
           'write-out = "%{http_code}"', 'header = "Accept: application/json"', 'max-time = 600'};
  if ~strcmp(method, 'GET'), lines{end+1} = ['request = ' quote(method)]; end
  if ~isempty(token), lines{end+1} = ['header = ' quote(['Authorization: Bearer ' token])]; end
  if ~any(strcmp(method, {'GET', 'DELETE'})) || ~isempty(body)
    bodyfile = private_tempfile();
    files{end+1} = bodyfile;
    cleanup = onCleanup(@() delete_files(files));
    write_text(bodyfile, json_text(body));
    lines{end+1} = 'header = "Content-Type: application/json"';
    lines{end+1} = ['data-binary = ' quote(['@' bodyfile])];
  end
  write_text(cfg, sprintf('%s\n', lines{:}));
  [st, out] = system(['curl -K "' cfg '" 2>&1']);
  out = strtrim(out);
  code = regexp(out, '(\d{3})$', 'tokens', 'once');
  if st ~= 0 || isempty(code) || strcmp(code{1}, '000')
    error('pealab:unreachable', 'cannot reach %s: %s', url, regexprep(out, '\d{3}$', ''));
  end
  status = str2double(code{1});
  text = '';
  if isempty(outfile)
    text = read_text(resp);
  end
  clear cleanup
end

function q = quote(s)
% A curl config string: double quotes, backslash and quote escaped.
  q = ['"' strrep(strrep(s, '\', '\\'), '"', '\"') '"'];
end

function t = json_text(body)
  if isempty(body) && ~isstruct(body) && ~isa(body, 'containers.Map')
    t = '';
  elseif ischar(body)
    t = body;
  else
    t = jsonencode(body);
  end
end

function p = private_tempfile()
% A new temporary file only its owner may read (it may hold the token).
  if ispc
    p = [tempname() '.pealab'];
    fclose(fopen(p, 'w'));
  else
    [st, out] = system('umask 077 && mktemp "${TMPDIR:-/tmp}/pealab-XXXXXX"');
    if st ~= 0, error('pealab:tempfile', 'cannot create a temporary file: %s', out); end
    p = strtrim(out);
  end
end

function write_text(path, text)
  f = fopen(path, 'w');
  if f < 0, error('pealab:tempfile', 'cannot write %s', path); end
  fwrite(f, unicode2native_or_bytes(text));
  fclose(f);
end

function b = unicode2native_or_bytes(text)
  try
    b = unicode2native(text, 'UTF-8');
  catch
    b = uint8(text);
  end
end

function t = read_text(path)
  f = fopen(path, 'r');
  if f < 0, t = ''; return; end
  bytes = fread(f, Inf, '*uint8')';
  fclose(f);
  try
    t = native2unicode(bytes, 'UTF-8');
  catch
    t = char(bytes);
  end
end

function delete_files(files)
  for k = 1:numel(files)
    if exist(files{k}, 'file'), delete(files{k}); end
  end
end
