function run = get_run(url, id, varargin)
%PEALAB.GET_RUN  A stored run (GET /api/runs/{id}) as a struct: status, metrics, config, channels...
%   Options: 'token'.
  opts = pealab.internal.options(varargin, struct('token', getenv('PEALAB_TOKEN')));
  run = pealab.request(url, 'GET', sprintf('/api/runs/%d', id), [], 'token', opts.token);
end
