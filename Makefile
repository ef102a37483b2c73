# Thin wrapper: the two commands of the README are `make serve` and `make test`.
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
# `make serve PORT=9000 DB=/tmp/lab.db`
PORT ?= 8080
DB ?= data/pealab.db

.PHONY: all deps configure build serve test bench clean web

all: build

deps:
	bash docker/install-deps.sh

configure: deps
	cmake -S . -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release

build: configure web
	cmake --build $(BUILD_DIR) -j $(JOBS)

# npm packages of the dashboard (uPlot) and of the browser tests (playwright-core), pinned by their
# lock files; npm ci runs again only when a lock file is newer than the installed tree.
web: deps web/node_modules/.package-lock.json tests/e2e/node_modules/.package-lock.json

web/node_modules/.package-lock.json: web/package.json web/package-lock.json
	cd web && npm ci --no-audit --no-fund --loglevel=error

tests/e2e/node_modules/.package-lock.json: tests/e2e/package.json tests/e2e/package-lock.json
	cd tests/e2e && npm ci --no-audit --no-fund --loglevel=error

serve: build
	mkdir -p $(dir $(DB))
	./$(BUILD_DIR)/pealab serve --listen 127.0.0.1:$(PORT) --db $(DB)

# Every test but the timed ones two at a time, then the timed ones (label `timing`: they assert a
# time or a ratio of times) one at a time, each retried once; both passes always run.
test: build
	@rc=0; \
	ctest --test-dir $(BUILD_DIR) --output-on-failure -j 2 -LE timing || rc=1; \
	ctest --test-dir $(BUILD_DIR) --output-on-failure -j 1 -L timing --repeat until-pass:2 || rc=1; \
	exit $$rc

bench: build
	./$(BUILD_DIR)/pealab bench

clean:
	rm -rf $(BUILD_DIR)
