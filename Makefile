# The newcomer's entry points. Every target installs what it needs first (scripts/install-deps.sh is
# idempotent and quick when everything is present).
BUILD ?= build
JOBS  ?= $(shell nproc)
CMAKE_FLAGS ?=
BIMLOC = $(BUILD)/apps/bimloc

.PHONY: all deps configure build test demo asan fuzz bench lint clean

all: build

deps:
	bash scripts/install-deps.sh

configure: deps
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)

# Everything: libraries, the CLI, tests and benchmarks.
build: configure
	cmake --build $(BUILD) -j $(JOBS)

# All tests (GoogleTest through ctest, names module/suite.case).
test: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

# The main job on the bundled sample building: summary, labelled clouds, the light database,
# simulated ToF frames with previews, and the building database (listed by GDAL's ogrinfo).
# Builds the `bimloc` CLI only (no tests, no benchmarks).
demo: configure
	cmake --build $(BUILD) -j $(JOBS) --target bimloc
	$(BIMLOC) info data/office_floor.gml
	mkdir -p $(BUILD)/demo
	$(BIMLOC) sample data/office_floor.gml -o $(BUILD)/demo/office_floor.pcd --density 100
	$(BIMLOC) sample data/office_floor.gml -o $(BUILD)/demo/office_a_walls.ply --room Room_OfficeA --classes InteriorWallSurface,FloorSurface
	$(BIMLOC) lights data/office_floor.gml -o $(BUILD)/demo/lights.geojson --gpkg $(BUILD)/demo/lights.gpkg --csv $(BUILD)/demo/lights.csv
	$(BIMLOC) simulate data/office_floor.gml --sensor sr4000 --random 3 --seed 1 --preview -o $(BUILD)/demo/tof
	$(BIMLOC) prepare data/office_floor.gml -o $(BUILD)/demo/office.gpkg
	ogrinfo -ro -so $(BUILD)/demo/office.gpkg
	$(BIMLOC) path $(BUILD)/demo/office.gpkg Room_OfficeA Room_Stair
	@echo "demo outputs in $(BUILD)/demo/"

# Debug build with AddressSanitizer + UndefinedBehaviorSanitizer: the core tests (text, PCD, atomic and
# staged outputs, camera) and the model tests (reader, geometry, frames, sampling). The 200 MB file test
# runs in the Release suite (`make test`): under ASan it would need several GB and minutes. More
# modules: `make asan ASAN_MODULES="core model survey"`.
ASAN_MODULES ?= core model
empty :=
space := $(empty) $(empty)
asan: deps
	cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Debug -DBIMLOC_SANITIZE=address,undefined -DBIMLOC_BUILD_BENCH=OFF
	cmake --build build-asan -j $(JOBS) --target $(addprefix tests_,$(ASAN_MODULES))
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
	  ctest --test-dir build-asan --output-on-failure -j $(JOBS) -R '^($(subst $(space),|,$(strip $(ASAN_MODULES))))/' -E 'RobustnessLarge'

# libFuzzer on the CityGML reader (FUZZ_SECONDS), then the PCD reader, the line-based readers (light
# list CSV, IMU CSV, TUM) and the image database (half as long each), seeded from fuzz/corpus/.
FUZZ_SECONDS ?= 60
FUZZ_SHORT = $(shell echo $$(( $(FUZZ_SECONDS) / 2 )))
fuzz: deps
	CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DBIMLOC_BUILD_FUZZ=ON -DBIMLOC_BUILD_TESTS=OFF -DBIMLOC_BUILD_BENCH=OFF \
	  -DBIMLOC_SANITIZE=address,undefined,fuzzer-no-link
	cmake --build build-fuzz -j $(JOBS) --target fuzzers
	bash fuzz/run.sh build-fuzz citygml $(FUZZ_SECONDS)
	bash fuzz/run.sh build-fuzz pcd $(FUZZ_SHORT)
	bash fuzz/run.sh build-fuzz text $(FUZZ_SHORT)
	bash fuzz/run.sh build-fuzz image_db $(FUZZ_SHORT) 65536

bench: build
	$(BUILD)/bench/bench_model

# clang-format on every C++ source, clang-tidy on core/ and model/ (the CI step).
lint: configure
	bash scripts/lint.sh $(BUILD)

clean:
	rm -rf $(BUILD) build-asan build-fuzz
