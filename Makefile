# Two commands do all set-up on a fresh Debian 12 machine: `make run` and `make test` (README.md).
BUILD       ?= build
JOBS        ?= $(shell nproc)
CONFIG      ?= config/telemand.yaml
CMAKE_FLAGS ?=

# Every Debian package the build, the tests and the tools need.
DEB_PACKAGES := build-essential cmake pkg-config libeigen3-dev liborocos-kdl-dev liburdfdom-dev \
  libode-dev libyaml-cpp-dev libgtest-dev libgmock-dev libbenchmark-dev libsystemd-dev \
  clang-22 libclang-rt-22-dev clang-format-22 clang-tidy-22 gnuplot-nox python3 cyclonedds-dev cyclonedds-tools openssl iproute2 nftables

.PHONY: all deps build run test lint bench install clean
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

$(BUILD)/CMakeCache.txt:
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo $(CMAKE_FLAGS)

build: deps $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS)

run: build
	$(BUILD)/daemon/telemand --config $(CONFIG)

# The code checks (docs/style.md): the format of every non-test source, clang-tidy on every
# non-test translation unit of the build's compile_commands.json (needs the build: generated headers).
lint: build
	tools/lint/lint.sh format
	tools/lint/lint.sh includes
	JOBS=$(JOBS) tools/lint/lint.sh tidy $(BUILD)

test: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTELEMAND_WERROR=ON $(CMAKE_FLAGS)
	cmake --build $(BUILD) -j $(JOBS)
	tools/lint/lint.sh format
	tools/lint/lint.sh includes
	JOBS=$(JOBS) tools/lint/lint.sh tidy $(BUILD)
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS) --timeout 900

bench: build
	cmake --build $(BUILD) -j $(JOBS) --target benchmarks
	@for b in $(BUILD)/tests/bench/bench_*; do [ -x "$$b" ] && "$$b"; done

install: build
	cmake --install $(BUILD) $(if $(PREFIX),--prefix $(PREFIX),)

clean:
	rm -rf $(BUILD)
