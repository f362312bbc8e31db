# The front door. `make demo` runs the product, `make test` passes the tests.
# Both install missing Debian packages (scripts/deps.sh) and build first.

BUILD      ?= build
ASAN_BUILD ?= build-asan
FUZZ_BUILD ?= build-fuzz
REL_BUILD  ?= build-release
JOBS       ?= $(shell nproc 2>/dev/null || echo 2)
CTEST_ARGS ?=

.PHONY: all deps build build-asan build-fuzz build-release demo test test-fast bench fuzz format clean

all: build

deps:
	@bash scripts/deps.sh

$(BUILD)/CMakeCache.txt: | deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCRANE_WERROR=ON

build: deps $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS)

$(ASAN_BUILD)/CMakeCache.txt: | deps
	cmake -S . -B $(ASAN_BUILD) -DCMAKE_BUILD_TYPE=Debug -DCRANE_SANITIZE=ON -DCRANE_WERROR=ON \
	      -DCRANE_BENCH=OFF -DCRANE_RENDER_TESTS=OFF

build-asan: deps $(ASAN_BUILD)/CMakeCache.txt
	cmake --build $(ASAN_BUILD) -j $(JOBS)

$(FUZZ_BUILD)/CMakeCache.txt: | deps
	CC=clang cmake -S . -B $(FUZZ_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCRANE_FUZZ=ON -DCRANE_WERROR=ON

build-fuzz: deps $(FUZZ_BUILD)/CMakeCache.txt
	cmake --build $(FUZZ_BUILD) -j $(JOBS)

# A plain Release build with GCC, as a packager or a user makes it: its optimiser finds
# warnings (-Wrestrict, -Wmaybe-uninitialized) that the other configurations do not.
$(REL_BUILD)/CMakeCache.txt: | deps
	CC=gcc cmake -S . -B $(REL_BUILD) -DCMAKE_BUILD_TYPE=Release -DCRANE_WERROR=ON

build-release: deps $(REL_BUILD)/CMakeCache.txt
	cmake --build $(REL_BUILD) -j $(JOBS)

demo: build
	@bash scripts/demo.sh $(BUILD)

# The normal build, then the suite again under ASan+UBSan (render tests excepted: Mesa's
# llvmpipe is not ours to leak-check; the rehearsals and the lossy-link test, label slow,
# too: 115 s and 77 s of the same server and client paths the integration tests run, which
# would make the whole over 10 minutes), then short fuzz runs, two at a time.
test: build build-asan build-fuzz build-release
	bash scripts/check-includes.sh
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS) $(CTEST_ARGS)
	cd $(ASAN_BUILD) && ctest --output-on-failure -j $(JOBS) -LE "slow|render|scenario" $(CTEST_ARGS)
	cd $(FUZZ_BUILD) && ctest --output-on-failure -j $(JOBS) -L fuzz $(CTEST_ARGS)

test-fast: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS) -L unit

bench: build
	@bash scripts/bench.sh $(BUILD)

fuzz: build-fuzz
	@bash scripts/fuzz.sh $(FUZZ_BUILD) 300

format:
	clang-format -i $$(git ls-files '*.c' '*.h')

clean:
	rm -rf $(BUILD) $(ASAN_BUILD) $(FUZZ_BUILD) $(REL_BUILD)
