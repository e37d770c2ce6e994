# Thin wrapper around CMake. `make demo` and `make check` install the Debian packages first.
# Every build re-runs the (cheap) CMake configure step with the flags below, so WERROR,
# SANITIZE, TSAN and PREFIX always take effect, whatever the build folder was configured with before.
BUILD    ?= build
SANITIZE ?= 0
TSAN     ?= 0
WERROR   ?= 0
PREFIX   ?= /usr/local
FUZZ_SECONDS ?= 60
JOBS     ?= $(shell nproc)

ifeq ($(SANITIZE),1)
  BUILD := build-sanitize
  CMAKE_FLAGS += -DPL_SANITIZE=ON -DCMAKE_BUILD_TYPE=Debug
  # LeakSanitizer on, every ASan/UBSan report fatal (also in the CLI runs the tests start)
  TEST_ENV := ASAN_OPTIONS=detect_leaks=1 \
              UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
else
  CMAKE_FLAGS += -DPL_SANITIZE=OFF
endif
ifeq ($(TSAN),1)
  BUILD := build-tsan
  CMAKE_FLAGS += -DPL_TSAN=ON -DCMAKE_BUILD_TYPE=Debug
  TEST_ENV := TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1
  # only the tests that run several threads
  CTEST_ARGS := -L threads
else
  CMAKE_FLAGS += -DPL_TSAN=OFF
endif
ifeq ($(WERROR),1)
  CMAKE_FLAGS += -DPL_WERROR=ON
else
  CMAKE_FLAGS += -DPL_WERROR=OFF
endif
CMAKE_FLAGS += -DCMAKE_INSTALL_PREFIX=$(PREFIX)

.PHONY: all deps build demo check bench install clean fuzz

all: build

deps:
	@scripts/install-deps

build:
	cmake -S . -B $(BUILD) $(CMAKE_FLAGS)
	cmake --build $(BUILD) -j $(JOBS)

demo: deps build
	OPENBLAS_NUM_THREADS=1 scripts/demo $(BUILD)/piezolink

check: deps build
	cd $(BUILD) && OPENBLAS_NUM_THREADS=1 $(TEST_ENV) ctest --output-on-failure -j $(JOBS) $(CTEST_ARGS)

bench: deps build
	@scripts/install-deps --interop
	OPENBLAS_NUM_THREADS=1 bench/run $(BUILD)

# libFuzzer harnesses (clang, ASan + UBSan), each run FUZZ_SECONDS seconds: scripts/fuzz.
fuzz:
	@scripts/install-deps --fuzz
	FUZZ_SECONDS=$(FUZZ_SECONDS) scripts/fuzz

# Installs into PREFIX (default /usr/local), whatever prefix the build folder had before.
install: build
	cmake --install $(BUILD) --prefix $(PREFIX)

clean:
	rm -rf build build-sanitize build-tsan build-fuzz report
