# web: static files served by `pealab serve`; uPlot is vendored from web/node_modules by npm.
