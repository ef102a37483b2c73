# Thin wrapper: the two commands of the README are `make serve` and `make test`.
BUILD_DIR ?= build
JOBS ?= $(shell nproc)

.PHONY: all deps configure build serve test bench clean web

all: build

deps:
	bash docker/install-deps.sh

configure: deps
	cmake -S . -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release

build: configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

serve: build
	mkdir -p data
	./$(BUILD_DIR)/pealab serve --listen 127.0.0.1:8080 --db data/pealab.db

test: build
	ctest --test-dir $(BUILD_DIR) --output-on-failure -j 2

bench: build
	./$(BUILD_DIR)/pealab bench

clean:
	rm -rf $(BUILD_DIR)
