function q = query(pairs)
% '?a=1&b=x%2Cy' from {'a', 1, 'b', 'x,y'}; a cellstr value joins with commas; [] is left out.
  parts = {};
  for k = 1:2:numel(pairs)
    v = pairs{k + 1};
    if isempty(v), continue; end
    if iscell(v), v = strjoin(v, ','); end
    if isnumeric(v) || islogical(v), v = num2str(v, 17); end
    parts{end+1} = [pairs{k} '=' encode(v)]; %#ok<AGROW>
  end
  q = '';
  if ~isempty(parts), q = ['?' strjoin(parts, '&')]; end
end

function e = encode(s)
  e = '';
  for c = s
    if any(c == ['A':'Z' 'a':'z' '0':'9' '-_.~,']) 
      e = [e c]; %#ok<AGROW>
    else
      e = [e sprintf('%%%02X', double(c))]; %#ok<AGROW>
    end
  end
end
