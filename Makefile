# The two commands a new user needs: `make demo` and `make test`. Everything else is a helper.
BUILD      ?= build
ASAN_BUILD ?= build-asan
JOBS       ?= $(shell nproc)

.PHONY: setup build demo test test-asan bench clean

setup:
	@bash scripts/setup.sh

$(BUILD)/build.ninja:
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release -DLAPKNOT_UNITY_BUILD=ON

build: setup $(BUILD)/build.ninja
	cmake --build $(BUILD) -j $(JOBS)

demo: build
	./$(BUILD)/apps/lapknot/lapknot demo

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

$(ASAN_BUILD)/build.ninja:
	cmake -S . -B $(ASAN_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1" -DLAPKNOT_SANITIZE=ON -DLAPKNOT_BENCHMARKS=OFF -DLAPKNOT_UNITY_BUILD=ON

# The tests labelled long-physics (cmake/lapknot.cmake, LONG_PHYSICS) are left out here: long
# physics runs whose code shorter tests take through the sanitizers (`ctest -L long-physics` runs them).
test-asan: setup $(ASAN_BUILD)/build.ninja
	cmake --build $(ASAN_BUILD) -j $(JOBS)
	cd $(ASAN_BUILD) && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  LAPKNOT_SANITIZED=1 ctest --output-on-failure -j $(JOBS) -LE long-physics

bench: build
	./$(BUILD)/bench/lapknot_bench

clean:
	rm -rf $(BUILD) $(ASAN_BUILD)
