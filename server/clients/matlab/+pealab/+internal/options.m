function opts = options(args, defaults)
% Name/value pairs over defaults; an unknown name is an error naming it.
  opts = defaults;
  if mod(numel(args), 2) ~= 0
    error('pealab:options', 'options come as name/value pairs');
  end
  for k = 1:2:numel(args)
    name = lower(args{k});
    if ~ischar(name) || ~isfield(defaults, name)
      error('pealab:options', 'unknown option ''%s'' (options: %s)', args{k}, strjoin(fieldnames(defaults)', ', '));
    end
    opts.(name) = args{k + 1};
  end
end
