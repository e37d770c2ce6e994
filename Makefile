# Thin wrapper around CMake. `make demo` and `make check` install the Debian packages first.
BUILD    ?= build
SANITIZE ?= 0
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
endif
ifeq ($(WERROR),1)
  CMAKE_FLAGS += -DPL_WERROR=ON
endif

.PHONY: all deps build demo check bench install clean fuzz

all: build

deps:
	@scripts/install-deps

$(BUILD)/Makefile: CMakeLists.txt
	cmake -S . -B $(BUILD) $(CMAKE_FLAGS) -DCMAKE_INSTALL_PREFIX=$(PREFIX)

build: $(BUILD)/Makefile
	cmake --build $(BUILD) -j $(JOBS)

demo: deps build
	OPENBLAS_NUM_THREADS=1 scripts/demo $(BUILD)/piezolink

check: deps build
	cd $(BUILD) && OPENBLAS_NUM_THREADS=1 $(TEST_ENV) ctest --output-on-failure -j $(JOBS)

bench: deps build
	@scripts/install-deps --interop
	OPENBLAS_NUM_THREADS=1 bench/run $(BUILD)

# libFuzzer harnesses (clang, ASan + UBSan), each run FUZZ_SECONDS seconds: scripts/fuzz.
fuzz:
	@scripts/install-deps --fuzz
	FUZZ_SECONDS=$(FUZZ_SECONDS) scripts/fuzz

install: build
	cmake --install $(BUILD)

clean:
	rm -rf build build-sanitize build-fuzz report
