# Two commands do all set-up on a fresh Debian 12 machine: `make run` and `make test` (README.md).
BUILD       ?= build
JOBS        ?= $(shell nproc)
CONFIG      ?= config/telemand.yaml
CMAKE_FLAGS ?=
# make bench RT_FLOOR_ARGS='--rounds 3 --seconds 60': the cyclictest ratio run (tests/bench/rt_floor.py --help)
RT_FLOOR_ARGS ?=

# Every Debian package the build, the tests and the tools need.
DEB_PACKAGES := build-essential cmake pkg-config libeigen3-dev liborocos-kdl-dev liburdfdom-dev \
  libode-dev libyaml-cpp-dev libgtest-dev libgmock-dev libbenchmark-dev libsystemd-dev \
  clang-22 libclang-rt-22-dev clang-format-22 clang-tidy-22 gnuplot-nox python3 cyclonedds-dev cyclonedds-tools openssl iproute2 nftables \
  nodejs libzstd-dev libwebsockets-dev rt-tests file lintian

.PHONY: all deps npm-deps build run test lint bench install deb clean
all: build

deps:
	@missing=$$(for p in $(DEB_PACKAGES); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  cmd="apt-get install -y --no-install-recommends $$missing"; \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "Installing missing Debian packages: $$missing"; \
	    (apt-get update -qq || true) && DEBIAN_FRONTEND=noninteractive $$cmd; \
	  else \
	    echo "Missing Debian packages. Run as root:"; echo "  sudo apt-get update && sudo $$cmd"; exit 1; \
	  fi; \
	fi

# The formats' reference implementations from the npm registry (tests/npm/package.json, pinned by
# the committed lockfile): installed here, by make, never during a build. Skipped when the
# installed tree already matches the lockfile.
NPM_DIR := tests/npm
npm-deps: deps
	@if ! command -v npm >/dev/null; then \
	  if [ "$$(id -u)" = 0 ]; then DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends npm; \
	  else echo "npm missing. Run as root:"; echo "  sudo apt-get install -y --no-install-recommends npm"; exit 1; fi; \
	fi
	@if [ ! -f $(NPM_DIR)/node_modules/.package-lock.json ] || ! cmp -s $(NPM_DIR)/package-lock.json $(NPM_DIR)/.installed-lock; then \
	  echo "npm ci in $(NPM_DIR) (package-lock.json)"; \
	  (cd $(NPM_DIR) && npm ci --no-audit --no-fund --ignore-scripts) && cp $(NPM_DIR)/package-lock.json $(NPM_DIR)/.installed-lock; \
	fi

$(BUILD)/CMakeCache.txt:
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo $(CMAKE_FLAGS)

build: deps npm-deps $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS)

run: build
	$(BUILD)/daemon/telemand --config $(CONFIG)

# The code checks (docs/style.md): the format of every non-test source, clang-tidy on every
# non-test translation unit of the build's compile_commands.json (needs the build: generated headers).
lint: build
	tools/lint/lint.sh format
	tools/lint/lint.sh includes
	JOBS=$(JOBS) tools/lint/lint.sh tidy $(BUILD)

test: deps npm-deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTELEMAND_WERROR=ON $(CMAKE_FLAGS)
	cmake --build $(BUILD) -j $(JOBS)
	tools/lint/lint.sh format
	tools/lint/lint.sh includes
	JOBS=$(JOBS) tools/lint/lint.sh tidy $(BUILD)
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS) --timeout 900

bench: build
	cmake --build $(BUILD) -j $(JOBS) --target benchmarks
	@for b in $(BUILD)/tests/bench/bench_*; do [ -x "$$b" ] && "$$b"; done
	python3 tests/bench/rt_floor.py --build $(BUILD) --config $(CONFIG) $(RT_FLOOR_ARGS)
	tests/bench/flight_recorder.sh $(BUILD)

install: build
	cmake --install $(BUILD) $(if $(PREFIX),--prefix $(PREFIX),)

# The Debian package (docs/packaging.md): CPack's DEB generator on the build tree (cmake/deb.cmake),
# Depends from dpkg-shlibdeps, then lintian on it. Writes $(BUILD)/deb/telemand_<version>_<arch>.deb.
deb: build
	rm -f $(BUILD)/deb/telemand_*.deb
	cd $(BUILD) && cpack --config CPackConfig.cmake
	lintian --info $(BUILD)/deb/telemand_*.deb || true

clean:
	rm -rf $(BUILD)
