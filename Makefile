# shoal — the two commands a user needs:
#   make demo   install what is missing, build, run the default scene (the quick submerged collapse)
#   make test   install what is missing, build, run the whole CTest suite
#
# Bring your own Kokkos 4.x (CUDA/HIP): make test KOKKOS_ROOT=/path/to/kokkos
# (the dependency script then leaves Kokkos alone).

SHOAL_DEPS_PREFIX ?= /opt/shoal-deps/kokkos-3.4.01-openmp
KOKKOS_ROOT ?=
BUILD_DIR ?= build
BUILD_TYPE ?= Release
SANITIZE ?=
JOBS ?= $(shell nproc)
DEMO_SCENE ?= cases/demo/settling_box.toml
CTEST_ARGS ?=
PYTHON ?= $(shell test -x /usr/bin/python3 && echo /usr/bin/python3 || echo python3)
POST = $(PYTHON) python/shoal-post

ifeq ($(strip $(KOKKOS_ROOT)),)
  KOKKOS_PREFIX := $(SHOAL_DEPS_PREFIX)
  DEPS_ENV :=
else
  KOKKOS_PREFIX := $(KOKKOS_ROOT)
  DEPS_ENV := SHOAL_SKIP_KOKKOS=1
endif

export OMP_PROC_BIND ?= spread
export OMP_PLACES ?= threads

.PHONY: all deps configure build test demo demo-settling demo-collapse bench sanitize clean

all: build

deps:
	@$(DEPS_ENV) SHOAL_DEPS_PREFIX=$(SHOAL_DEPS_PREFIX) bash scripts/install-deps.sh

$(BUILD_DIR)/Makefile:
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) \
	  -DCMAKE_PREFIX_PATH=$(KOKKOS_PREFIX) -DSHOAL_SANITIZE=$(SANITIZE)

configure: deps $(BUILD_DIR)/Makefile

build: configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) $(CTEST_ARGS)

# The submerged collapse of the small dense column: prepare the packing (once),
# remove the gate under water, plot front, deposit, pore pressure at the probes and the
# excess-pressure / effective-stress fields (about 15 minutes on 2 cores).
demo: build
	@test -f results/quick_prepare_small/packing.h5 || $(BUILD_DIR)/shoal run cases/column_collapse/quick_prepare_small.toml --out results/quick_prepare_small
	$(BUILD_DIR)/shoal run cases/column_collapse/quick_wet_dense.toml --out results/quick_wet_dense
	@$(POST) plot-collapse results/quick_wet_dense
	@$(POST) plot-pore-pressure results/quick_wet_dense
	@echo "shoal demo: plots in results/quick_wet_dense/*.png; open results/quick_wet_dense/particles.xmf, fields.xmf, cg.xmf in ParaView"
	@echo "shoal demo: this 16 d column (phi 0.555, at critical state for mu = 0.5) does not dilate, so its base pressurises rather than"
	@echo "  sucks (docs/validation.md, 'Closed box and open top'); the study's dense suction and loose overpressure show on the tiny"
	@echo "  frictionlessly poured pair at the study's pore-pressure ratio (regression.wet_collapse; 'Viscosity-scaled tiny columns')"

# The one-minute demo: 2000 grains settle in a box.
demo-settling: build
	$(BUILD_DIR)/shoal run $(DEMO_SCENE) --out results/demo
	@$(POST) plot-timeseries results/demo && echo "shoal demo-settling: plots in results/demo/*.png"
	@echo "shoal demo-settling: results in results/demo/ (open results/demo/particles.xmf in ParaView)"

# The dry column collapse on the small column: prepare the packing, remove the
# gate, plot front, deposit and side views (about 10 minutes on 2 cores).
demo-collapse: build
	$(BUILD_DIR)/shoal run cases/column_collapse/quick_prepare_small.toml --out results/quick_prepare_small
	$(BUILD_DIR)/shoal run cases/column_collapse/quick_dry_dense.toml --out results/quick_dry_dense
	@$(POST) plot-collapse results/quick_dry_dense && echo "shoal demo-collapse: plots in results/quick_dry_dense/"

# The benchmarks that fit this machine (~10 min): perf/results/bench/bench.{csv,md,png}.
bench: build
	bash perf/bench_all.sh $(BUILD_DIR)

# Address + undefined-behaviour sanitizer build of the whole suite.
sanitize:
	$(MAKE) test BUILD_DIR=build-sanitize BUILD_TYPE=RelWithDebInfo SANITIZE=address,undefined

clean:
	rm -rf $(BUILD_DIR) build-sanitize
