function run = update(url, id, varargin)
%PEALAB.UPDATE  Set a stored run's tags and/or note; returns the run as pealab.get_run does.
%   R = pealab.update(URL, ID, 'tags', {'baseline', 'lab b'}) replaces the run's tags (a set:
%   duplicates go; {} removes them all); pealab.update(URL, ID, 'note', 'text') sets its note.
%   Both may be given at once; what is not given stays. 'token', T as elsewhere.
%   Then pealab.runs(URL, 'tag', 'baseline') lists the runs with that tag.
  opts = pealab.internal.options(varargin, struct('tags', {{}}, 'note', [], 'token', getenv('PEALAB_TOKEN')));
  given = varargin(1:2:end);
  body = struct();
  if any(strcmpi(given, 'tags'))
    tags = opts.tags;
    if ischar(tags), tags = {tags}; end
    if ~iscellstr(tags), error('pealab:options', 'tags: expected a cell array of strings'); end
    body.tags = tags(:)';
  end
  if any(strcmpi(given, 'note'))
    if ~ischar(opts.note), error('pealab:options', 'note: expected a string'); end
    body.note = opts.note;
  end
  if isempty(fieldnames(body)), error('pealab:options', 'give ''tags'' and/or ''note'''); end
  run = pealab.request(url, 'PATCH', sprintf('/api/runs/%d', round(id)), body, 'token', opts.token);
end
