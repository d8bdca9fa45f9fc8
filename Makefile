# boothscan — plain GNU Makefile.
#
#   make            build everything (libraries, boothscan, boothscand, tests)
#   make deps       install the Debian packages the build and tests need (idempotent)
#   make test       deps + build + run every test suite (the README's test command)
#   make test-vm    the hal tests against real kernel drivers in a QEMU guest
#   make demo       deps + build + run the main job on the bundled default
#   make bench      build and run the benchmarks (figures printed, nothing asserted)
#   make texture-seeds  the texture recovery's figures over synth seeds 1-6 (tools/texture_seeds.sh)
#   make install    install into $(DESTDIR)$(PREFIX)
#
# Variables: V=1 (show commands), CROSS_COMPILE=aarch64-linux-gnu- (arm64),
# BUILD=dir (object tree, default build/ or build/arm64/), PREFIX, DESTDIR,
# SANITIZE=address,undefined, VM_TESTS=0 (make test without test-vm).

SHELL := /bin/bash
.DEFAULT_GOAL := all

# ---------------------------------------------------------------- reliability: build dir per sanitizer
# SANITIZE=... builds into its own object tree (never mixed with the plain
# build): address[,undefined] -> build/asan, thread -> build/tsan, else
# build/san-<list>. UBSan stops at the first report (CI must fail on it).
rel_comma := ,
ifneq ($(SANITIZE),)
BUILD ?= build/$(or $(if $(findstring fuzzer,$(SANITIZE)),fuzz),$(if $(filter address address$(rel_comma)undefined undefined$(rel_comma)address,$(SANITIZE)),asan),$(if $(filter thread,$(SANITIZE)),tsan),san-$(subst $(rel_comma),-,$(SANITIZE)))
# -O1 keeps sanitizer reports readable and halves the build time of -O2;
# -g1 (line tables) as below.
OPT ?= -O1 -g1
# g++ 12's instrumentation makes -Wmaybe-uninitialized fire inside OpenMesh's
# and libstdc++'s headers (PropertyT::push_back); the plain build keeps it.
override CXXFLAGS += $(if $(filter g++%,$(notdir $(CXX))),-Wno-maybe-uninitialized)
ifneq ($(findstring undefined,$(SANITIZE)),)
override CXXFLAGS += -fno-sanitize-recover=all
override LDFLAGS += -fno-sanitize-recover=all
endif
# The QEMU guest's tests belong to the plain build.
VM_TESTS ?= 0
endif
# clang 16 has what libstdc++ 12's <expected> needs (P0848) but still says
# __cpp_concepts 201907L, below the 202002L <expected> checks for.
ifneq ($(findstring clang,$(notdir $(CXX))),)
override CXXFLAGS += -D__cpp_concepts=202002L -Wno-macro-redefined
endif
# ---------------------------------------------------------------- end reliability: build dir

CROSS_COMPILE ?=
# `CXX ?=` would do nothing: make predefines CXX. Honour the prefix only when
# the user did not pick a compiler.
ifeq ($(origin CXX),default)
CXX := $(CROSS_COMPILE)g++
endif
ifeq ($(origin AR),default)
AR := $(CROSS_COMPILE)ar
endif
PKG_CONFIG ?= pkg-config

ifneq ($(CROSS_COMPILE),)
BUILD ?= build/arm64
# No cross pkg-config exists on Debian 12; point the host one at the target's .pc files.
export PKG_CONFIG_LIBDIR ?= /usr/lib/aarch64-linux-gnu/pkgconfig:/usr/share/pkgconfig
MULTIARCH := aarch64-linux-gnu
else
BUILD ?= build
MULTIARCH := $(shell $(CXX) -print-multiarch 2>/dev/null)
endif

PREFIX ?= /usr/local
DESTDIR ?=
SANITIZE ?=

ifeq ($(V),1)
Q :=
else
Q := @
endif

VERSION := $(shell cat VERSION 2>/dev/null || echo 0.0.0)

# Goals that must work before any library is installed.
NO_LIB_GOALS := deps deps-arm64 deps-deb test demo clean help
NEED_LIBS := $(if $(MAKECMDGOALS),$(filter-out $(NO_LIB_GOALS),$(MAKECMDGOALS)),all)

# ---------------------------------------------------------------- libraries
# pkg_flags(module, debian-package): cflags+libs, or stop naming the package.
define pkg_check
$(if $(shell $(PKG_CONFIG) --exists $(1) && echo yes),,$(error pkg-config module '$(1)' not found: install the Debian package '$(2)' (or run 'make deps')))
endef
pkg_cflags = $(shell $(PKG_CONFIG) --cflags $(1))
pkg_libs = $(shell $(PKG_CONFIG) --libs $(1))

CORE_PKGS := eigen3 openmesh libpng libturbojpeg nlohmann_json
CONFIG_PKGS := tomlplusplus
HAL_PKGS := libgpiod
DAEMON_PKGS := libsystemd
TEST_PKGS := gtest gmock

ifneq ($(NEED_LIBS),)
$(call pkg_check,eigen3,libeigen3-dev)
$(call pkg_check,openmesh,libopenmesh-dev)
$(call pkg_check,libpng,libpng-dev)
$(call pkg_check,libturbojpeg,libturbojpeg0-dev)
$(call pkg_check,nlohmann_json,nlohmann-json3-dev)
$(call pkg_check,tomlplusplus,libtomlplusplus-dev)
$(call pkg_check,libgpiod,libgpiod-dev)
$(call pkg_check,libsystemd,libsystemd-dev)
$(call pkg_check,gtest,libgtest-dev)
$(call pkg_check,gmock,libgmock-dev)
$(if $(wildcard /usr/include/opencv4/opencv2/video.hpp),,$(error OpenCV headers not found: install libopencv-core-dev libopencv-imgproc-dev libopencv-video-dev (or run 'make deps')))
endif

# OpenCV is the one library not taken from pkg-config: opencv4.pc lives in
# libopencv-dev, which pulls ~250 packages (GDAL, VTK, ...) and has no arm64
# build that installs beside the host's. The product uses two modules, from their
# own -dev packages; -isystem keeps their C++23 deprecation warnings out of ours.
# A third, video, is linked into the unit tests only: its pyramidal
# Lucas-Kanade is the reference core/lk_flow's tests compare against.
OPENCV_CFLAGS := -isystem /usr/include/opencv4
OPENCV_LIBS := -lopencv_imgproc -lopencv_core

# OpenMesh's arm64 runtime package has no .so link; name the file.
ifneq ($(CROSS_COMPILE),)
OPENMESH_LIBS := /usr/lib/$(MULTIARCH)/libOpenMeshCore.so.9.0
else
OPENMESH_LIBS := -lOpenMeshCore
endif

# libcamera is optional: built in when pkg-config finds it.
HAVE_LIBCAMERA := $(shell $(PKG_CONFIG) --exists libcamera && echo 1)

# ---------------------------------------------------------------- flags
CXXSTD := -std=c++2b
# -g1: line tables only, enough for file:line in backtraces, perf and the
# sanitizers' reports; each object compiles in about three quarters of the
# time of -g (measured on core/track.cpp, tests/unit/lk_flow_test.cpp and
# tests/quality/texture_recovery_test.cpp: 6.2 -> 4.7, 6.8 -> 4.8, 5.1 ->
# 4.0 s). For a debugger's view of variables: make OPT='-O2 -g' (or -O0 -g).
OPT ?= -O2 -g1
WARN := -Wall -Wextra -Wshadow -Wnon-virtual-dtor -Wno-missing-field-initializers
# g++ 12 for arm64 (not for x86-64) inlines OpenMesh's PropertyT<Vec3d>::push_back(T())
# far enough to warn that VectorT's default constructor leaves the value
# uninitialized, which is OpenMesh's design (a header not ours to change).
ifneq ($(CROSS_COMPILE),)
WARN += -Wno-maybe-uninitialized
endif
CPPFLAGS_ALL := -I. $(OPENCV_CFLAGS) \
  $(filter-out -I/usr/include/opencv4,$(call pkg_cflags,$(CORE_PKGS) $(CONFIG_PKGS) $(HAL_PKGS) $(DAEMON_PKGS))) \
  -DBOOTHSCAN_VERSION=\"$(VERSION)\" $(if $(HAVE_LIBCAMERA),-DBOOTHSCAN_HAVE_LIBCAMERA=1 $(call pkg_cflags,libcamera))
# OpenMesh's property accessors (point(), data(), status() ...) assert on a
# std::string type name built per call: one heap allocation per access unless
# NDEBUG. Set for every object alike (inline code must be compiled one way).
CPPFLAGS_ALL += -DNDEBUG
ifneq ($(SANITIZE),)
SAN_FLAGS := -fsanitize=$(SANITIZE) -fno-omit-frame-pointer
endif
# No fused multiply-add contraction: g++ contracts a*b+c into one fmadd on
# arm64 (not on x86-64 without -mfma), which rounds once instead of twice, so
# the two builds would compute different meshes from the same recording.
FP_FLAGS := -ffp-contract=off
CXXFLAGS_ALL := $(CXXSTD) $(OPT) $(FP_FLAGS) $(WARN) -MMD -MP -fPIC $(SAN_FLAGS) $(CXXFLAGS)
LDFLAGS_ALL := $(SAN_FLAGS) $(LDFLAGS)

CORE_LIBS := $(OPENCV_LIBS) $(OPENMESH_LIBS) $(call pkg_libs,libpng libturbojpeg)
CONFIG_LIBS := $(call pkg_libs,tomlplusplus)
HAL_LIBS := $(call pkg_libs,libgpiod) $(if $(HAVE_LIBCAMERA),$(call pkg_libs,libcamera))
DAEMON_LIBS := $(call pkg_libs,libsystemd)
GTEST_LIBS := $(call pkg_libs,gtest_main gmock) -lpthread

# ---------------------------------------------------------------- sources
CORE_SRC := $(wildcard core/*.cpp)
CONFIG_SRC := $(wildcard config/*.cpp)
HAL_SRC := $(filter-out $(if $(HAVE_LIBCAMERA),,hal/libcamera_%.cpp),$(wildcard hal/*.cpp))
SYNTH_SRC := $(wildcard tools/synth/*.cpp)
CLI_SRC := $(wildcard tools/*.cpp)
DAEMON_SRC := $(filter-out daemon/main.cpp,$(wildcard daemon/*.cpp))
DAEMON_MAIN := $(wildcard daemon/main.cpp)
UNIT_SRC := $(wildcard tests/unit/*_test.cpp)
INTEG_SRC := $(wildcard tests/integration/*_test.cpp)
QUALITY_SRC := $(wildcard tests/quality/*_test.cpp)
SYSTEM_SRC := $(wildcard tests/system/*_test.cpp)
TEST_SUPPORT_SRC := $(wildcard tests/support/*.cpp)
ORACLE_SRC := $(wildcard tests/oracle/*_test.cpp)
BENCH_SRC := $(wildcard tests/bench/*_bench.cpp)
VM_GUEST_SRC := $(wildcard tests/vm_guest/*_test.cpp)

obj = $(patsubst %.cpp,$(BUILD)/obj/%.o,$(1))

LIB_CORE := $(BUILD)/lib/libboothscan_core.a
LIB_CONFIG := $(BUILD)/lib/libboothscan_config.a
LIB_HAL := $(BUILD)/lib/libboothscan_hal.a
LIB_SYNTH := $(BUILD)/lib/libboothscan_synth.a
LIB_DAEMON := $(BUILD)/lib/libboothscan_daemon.a
BIN_CLI := $(BUILD)/bin/boothscan
BIN_DAEMON := $(if $(DAEMON_MAIN),$(BUILD)/bin/boothscand)
TEST_UNIT := $(if $(UNIT_SRC),$(BUILD)/tests/unit_tests)
TEST_INTEG := $(if $(INTEG_SRC),$(BUILD)/tests/integration_tests)
TEST_QUALITY := $(if $(QUALITY_SRC),$(BUILD)/tests/quality_tests)
TEST_SYSTEM := $(if $(SYSTEM_SRC),$(BUILD)/tests/system_tests)
TEST_ORACLE := $(patsubst tests/oracle/%.cpp,$(BUILD)/tests/%,$(ORACLE_SRC))
BENCHES := $(patsubst tests/bench/%.cpp,$(BUILD)/bench/%,$(BENCH_SRC))
TEST_VM_GUEST := $(if $(VM_GUEST_SRC),$(BUILD)/tests/vm_guest_tests)

ALL_LIBS := $(LIB_DAEMON) $(LIB_HAL) $(LIB_SYNTH) $(LIB_CONFIG) $(LIB_CORE)
LINK_LIBS := $(DAEMON_LIBS) $(HAL_LIBS) $(CONFIG_LIBS) $(CORE_LIBS) -lpthread

# ---------------------------------------------------------------- daemon/hal tests and bench
# The VM guest runs the real boothscand and boothscan (from the host's tree,
# shared over 9p); the daemon benchmark starts the real boothscand.
test-vm: $(BIN_CLI) $(BIN_DAEMON)
bench: $(BIN_CLI) $(BIN_DAEMON)

.PHONY: all deps deps-arm64 test test-vm quality demo bench clean help install check-tests texture-seeds \
  test-arm64 insn-arm64 deb deps-deb lint-deb test-deb
all: $(BIN_CLI) $(BIN_DAEMON) $(TEST_UNIT) $(TEST_INTEG) $(TEST_QUALITY) $(TEST_SYSTEM) $(TEST_ORACLE) $(BENCHES) $(TEST_VM_GUEST)

$(BUILD)/obj/%.o: %.cpp
	@mkdir -p $(@D)
	@$(if $(Q),echo "  CXX     $<")
	$(Q)$(CXX) $(CPPFLAGS_ALL) $(CXXFLAGS_ALL) -c $< -o $@

# An empty archive is valid, so a module with no sources yet still links.
$(BUILD)/lib/%.a:
	@mkdir -p $(@D)
	@$(if $(Q),echo "  AR      $@")
	$(Q)rm -f $@ && $(AR) rcs $@ $^

$(LIB_CORE): $(call obj,$(CORE_SRC))
$(LIB_CONFIG): $(call obj,$(CONFIG_SRC))
$(LIB_HAL): $(call obj,$(HAL_SRC))
$(LIB_SYNTH): $(call obj,$(SYNTH_SRC))
$(LIB_DAEMON): $(call obj,$(DAEMON_SRC))

$(BIN_CLI): $(call obj,$(CLI_SRC)) $(ALL_LIBS)
	@mkdir -p $(@D)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CXX) $(LDFLAGS_ALL) -o $@ $(call obj,$(CLI_SRC)) $(ALL_LIBS) $(LINK_LIBS)

$(BUILD)/bin/boothscand: $(call obj,$(DAEMON_MAIN)) $(ALL_LIBS)
	@mkdir -p $(@D)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CXX) $(LDFLAGS_ALL) -o $@ $(call obj,$(DAEMON_MAIN)) $(ALL_LIBS) $(LINK_LIBS)

$(BUILD)/tests/unit_tests: $(call obj,$(UNIT_SRC) $(TEST_SUPPORT_SRC)) $(ALL_LIBS)
	@mkdir -p $(@D)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CXX) $(LDFLAGS_ALL) -o $@ $(call obj,$(UNIT_SRC) $(TEST_SUPPORT_SRC)) $(ALL_LIBS) $(LINK_LIBS) $(GTEST_LIBS)

$(BUILD)/tests/integration_tests: $(call obj,$(INTEG_SRC) $(TEST_SUPPORT_SRC)) $(ALL_LIBS)
	@mkdir -p $(@D)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CXX) $(LDFLAGS_ALL) -o $@ $(call obj,$(INTEG_SRC) $(TEST_SUPPORT_SRC)) $(ALL_LIBS) $(LINK_LIBS) $(GTEST_LIBS)

# System tests start build/bin/boothscand (and the CLI) as real processes.
$(BUILD)/tests/system_tests: $(call obj,$(SYSTEM_SRC) $(TEST_SUPPORT_SRC)) $(ALL_LIBS) | $(BIN_CLI) $(BIN_DAEMON)
	@mkdir -p $(@D)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CXX) $(LDFLAGS_ALL) -o $@ $(call obj,$(SYSTEM_SRC) $(TEST_SUPPORT_SRC)) $(ALL_LIBS) $(LINK_LIBS) $(GTEST_LIBS)

# Runs only inside the QEMU guest of tests/vm/run.sh (real vivid, vimc, gpio-sim).
$(BUILD)/tests/vm_guest_tests: $(call obj,$(VM_GUEST_SRC)) $(ALL_LIBS)
	@mkdir -p $(@D)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CXX) $(LDFLAGS_ALL) -o $@ $(call obj,$(VM_GUEST_SRC)) $(ALL_LIBS) $(LINK_LIBS) $(GTEST_LIBS)

# Quality targets of the open issues, measured against synth ground truth. Not
# part of `make test` until they hold: `make quality` runs them and prints the
# figures. The cases that meet every target do run in `make test`
# (QUALITY_MET, ~20 s on 2 cores; the 200 random seeds render their capture frame only), so that they keep meeting them.
QUALITY_MET_GEOMETRY := Scenarios/GeometryQuality.*/no_occlusion_*:Scenarios/GeometryQuality.*/arm_across_*:GeometryQualitySeeds.*
QUALITY_MET_TEXTURE := Synth/SwayRegistration.*:Synth/TextureRecovery.*/arm_across:Synth/TextureRecovery.*/arm_across_sway:Synth/TextureRecovery.*/both_arms:Synth/TextureRecovery.*/side_step:Synth/TextureRecovery.*/side_step_sway
QUALITY_MET := $(QUALITY_MET_GEOMETRY):$(QUALITY_MET_TEXTURE):TextureQuality.ComparesSourceRulesOnSynthScenarios
$(BUILD)/tests/quality_tests: $(call obj,$(QUALITY_SRC) $(TEST_SUPPORT_SRC)) $(ALL_LIBS)
	@mkdir -p $(@D)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CXX) $(LDFLAGS_ALL) -o $@ $(call obj,$(QUALITY_SRC) $(TEST_SUPPORT_SRC)) $(ALL_LIBS) $(LINK_LIBS) $(GTEST_LIBS)

# --- texture recovery: the integration tests read the written OBJ back with
# tinyobjloader (libtinyobjloader-dev, in DEB_TEST) and `assimp info`
# (assimp-utils).
$(BUILD)/tests/integration_tests: LINK_LIBS += $(call pkg_libs,tinyobjloader)
$(BUILD)/tests/unit_tests: LINK_LIBS += -lopencv_video
# --- end texture recovery

quality: $(TEST_QUALITY)
	@tests/run_suites.sh $(TEST_QUALITY)

# The CGAL oracle: CGAL is a test-only dependency (never in the product).
$(BUILD)/obj/tests/oracle/%.o: OPT := -O1
$(BUILD)/tests/%_test: $(BUILD)/obj/tests/oracle/%_test.o $(ALL_LIBS)
	@mkdir -p $(@D)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CXX) $(LDFLAGS_ALL) -o $@ $< $(ALL_LIBS) $(LINK_LIBS) $(GTEST_LIBS) -lgmp -lmpfr

$(BUILD)/bench/%_bench: $(BUILD)/obj/tests/bench/%_bench.o $(call obj,$(TEST_SUPPORT_SRC)) $(ALL_LIBS)
	@mkdir -p $(@D)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CXX) $(LDFLAGS_ALL) -o $@ $< $(call obj,$(TEST_SUPPORT_SRC)) $(ALL_LIBS) $(LINK_LIBS) -lpthread

# ---------------------------------------------------------------- goals
# Debian packages: build, runtime tools used by tests, and test oracles.
DEB_BUILD := g++ make pkg-config libopencv-core-dev libopencv-imgproc-dev libopencv-video-dev \
  libopenmesh-dev libeigen3-dev libpng-dev libturbojpeg0-dev nlohmann-json3-dev \
  libtomlplusplus-dev libgpiod-dev libsystemd-dev libcamera-dev libv4l-dev
DEB_TEST := libgtest-dev libgmock-dev libbenchmark-dev libcgal-dev libgmp-dev libmpfr-dev \
  libtinyobjloader-dev assimp-utils
DEB_ALL := $(DEB_BUILD) $(DEB_TEST)

deps:
	@tools/install_deps.sh $(DEB_ALL)

# VM_TESTS=0 leaves out the kernel-driver tests (tests/vm/run.sh; a few minutes).
VM_TESTS ?= 1
# The build is the long part of a fresh `make test`: use every core.
JOBS ?= $(shell nproc 2>/dev/null || echo 2)
test: deps
	@$(MAKE) --no-print-directory -j$(JOBS) all
	@$(MAKE) --no-print-directory check-tests
	@$(if $(filter 1,$(VM_TESTS)),$(MAKE) --no-print-directory test-vm)

# Boots Debian's kernel under QEMU and runs $(TEST_VM_GUEST) against vivid,
# vimc and gpio-sim; prints a SKIP line and succeeds where the machine cannot.
test-vm: $(TEST_VM_GUEST)
	@tests/vm/run.sh

check-tests: all
	@tests/run_suites.sh $(TEST_UNIT) $(TEST_INTEG) $(TEST_SYSTEM) $(TEST_ORACLE)
	@echo "== the quality cases that meet their targets (QUALITY_MET)"
	@GTEST_FILTER='$(QUALITY_MET)' tests/run_suites.sh $(TEST_QUALITY)

demo: deps
	@$(MAKE) --no-print-directory -j$(JOBS) $(BIN_CLI) $(BIN_DAEMON)
	@tools/demo.sh $(BUILD)

bench: $(BENCHES)
	@for b in $(BENCHES); do echo "== $$b"; $$b || exit 1; done

install: all
	install -d $(DESTDIR)$(PREFIX)/bin
	install -m 0755 $(BIN_CLI) $(BIN_DAEMON) $(DESTDIR)$(PREFIX)/bin/

# ---------------------------------------------------------------- arm64 and the Debian package
# make deps-arm64   adds the arm64 architecture, the cross compiler, qemu-user-static
#                   and the :arm64 -dev packages (changes the machine: not in `make deps`)
# make test-arm64   cross-builds the test programs into build/arm64/ and runs the
#                   unit and integration suites as arm64 programs under qemu-aarch64-static
# make insn-arm64   instruction count of `boothscan reconstruct` on the demo recording (qemu-user)
#                   under qemu (and of the host binary under callgrind, for comparison)
# make deb          build/boothscan_$(VERSION)_<arch>.deb (arm64 with CROSS_COMPILE=...)
# make test-deb     lintian, then installs the amd64 package into a scratch root and checks it
DEB_ARM64_HOST := crossbuild-essential-arm64 qemu-user-static qemu-user
# Installed as PKG:arm64. These install beside the host's -dev packages;
# libopencv-dev, libopencv-imgcodecs-dev and libopenmesh-dev do not (the
# headers of OpenMesh, Eigen, nlohmann-json and CGAL are the host's).
DEB_ARM64_TARGET := libopencv-core-dev libopencv-imgproc-dev libopencv-video-dev libopenmesh1 \
  libpng-dev libturbojpeg0-dev libtomlplusplus-dev libgpiod-dev libsystemd-dev libcamera-dev \
  libgtest-dev libgmock-dev libbenchmark-dev libgmp-dev libmpfr-dev libtinyobjloader-dev
ARM64_PREFIX := aarch64-linux-gnu-
ARM64_BUILD := build/arm64
# The programs run under qemu-user are the arm64 product build itself
# (build/arm64, libcamera included). qemu finds the arm64 loader and libraries
# where multiarch installs them (/lib/ld-linux-aarch64.so.1,
# /usr/lib/aarch64-linux-gnu), so it is started without -L: with
# -L /usr/aarch64-linux-gnu, qemu-aarch64-static 7.2 hangs a forked child before
# it can exec, TBB's first parallel job and LTTng-UST's constructor (in
# libcamera), each spinning without a system call; without -L all three run.
ARM64_QEMU_MAKE = $(MAKE) --no-print-directory -j$(ARM64_JOBS) CROSS_COMPILE=$(ARM64_PREFIX) BUILD=$(ARM64_BUILD)
QEMU_ARM64 := qemu-aarch64-static
ARM64_JOBS ?= 2
# A suite under emulation that runs longer than this is killed and counted failed.
ARM64_SUITE_TIMEOUT_S ?= 1800

deps-arm64:
	@tools/install_deps_arm64.sh $(DEB_ARM64_HOST) -- $(DEB_ARM64_TARGET)

# The suites run from the source tree (they read config/ and tests/); each
# binary is started through qemu so no binfmt_misc registration is needed.
test-arm64:
	@$(ARM64_QEMU_MAKE) $(ARM64_BUILD)/tests/unit_tests $(ARM64_BUILD)/tests/integration_tests \
	  $(ARM64_BUILD)/bin/boothscan $(ARM64_BUILD)/bin/boothscand
	@BOOTHSCAN_BUILD=$(ARM64_BUILD) BOOTHSCAN_EXEC_WRAPPER="$(QEMU_ARM64)" \
	  BOOTHSCAN_SUITE_TIMEOUT_S=$(ARM64_SUITE_TIMEOUT_S) \
	  tests/run_suites.sh $(ARM64_BUILD)/tests/unit_tests $(ARM64_BUILD)/tests/integration_tests

insn-arm64:
	@$(ARM64_QEMU_MAKE) $(ARM64_BUILD)/bin/boothscan
	@$(MAKE) --no-print-directory $(BUILD)/bin/boothscan
	@tools/insn_count.sh $(BUILD) $(ARM64_BUILD)

DEB_ARCH := $(if $(CROSS_COMPILE),arm64,$(shell dpkg --print-architecture 2>/dev/null))
DEB_FILE := build/boothscan_$(VERSION)_$(DEB_ARCH).deb
deb: $(BIN_CLI) $(BIN_DAEMON)
	@tools/make_deb.sh $(BUILD) $(DEB_ARCH) $(VERSION) $(DEB_FILE) $(CROSS_COMPILE)

# lintian checks the package (errors fail the target; warnings are printed).
DEB_PACKAGING := lintian
deps-deb:
	@tools/install_deps.sh $(DEB_PACKAGING)

lint-deb: deb
	@echo "lintian $(DEB_FILE)"; lintian --fail-on error --no-tag-display-limit $(DEB_FILE)

test-deb: deps-deb lint-deb
	@tests/package/install_test.sh $(DEB_FILE)

clean:
	rm -rf build

texture-seeds: $(BIN_CLI)
	@BOOTHSCAN=$(BIN_CLI) tools/texture_seeds.sh -d $(BUILD)/texture-seeds

help:
	@sed -n '2,14p' Makefile | sed 's/^# \{0,1\}//'

# ---------------------------------------------------------------- reliability: sanitizers, fuzz, soak
#   make test                  also builds build/asan and runs the unit and integration
#                              suites under ASan+UBSan (SAN_TESTS=0 leaves that out)
#   make test SANITIZE=...     every suite of that sanitizer build (build/asan, build/tsan)
#   make test-tsan             the daemon's tests (system + daemon unit suites) under TSan
#   make fuzz                  clang + libFuzzer + ASan/UBSan: each tests/fuzz/*_fuzz.cpp
#                              for FUZZ_SECONDS (300), FUZZ_TIMEOUT s per input (10)
#   make soak                  2,000 captures on the real daemon; LeakSanitizer over 50
#                              (SOAK_CAPTURES, SOAK_LEAK_CAPTURES)
SAN_TESTS ?= 1
SAN_ENV := ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1
.PHONY: test-sanitize test-tsan fuzz fuzz-build soak
ifeq ($(SANITIZE),)
ifeq ($(SAN_TESTS),1)
test: test-sanitize
endif
endif
test-sanitize:
	@$(MAKE) --no-print-directory -j$(JOBS) SANITIZE=address,undefined build/asan/tests/unit_tests build/asan/tests/integration_tests \
	  build/asan/bin/boothscan
	@echo "== ASan+UBSan (build/asan)"
	@$(SAN_ENV) tests/run_suites.sh build/asan/tests/unit_tests build/asan/tests/integration_tests

# The daemon's threads: the loop, the worker, the replay cameras' feeders.
TSAN_UNIT_FILTER := FrameRing*:FramePairing*:ScanStore*:ScanId*:ScanHook*:StoreFaultHook*:*StoreFault*:*StoreLateFault*:ControlProtocol*:ReplayCamera*:CaptureHealth*:Debouncer*
# The crash-safety test's 100 scans and SIGKILLs take ~4 min under TSan and
# start no thread the other system tests do not; it runs in the normal build.
TSAN_SYSTEM_SKIP := CrashSafety.*
test-tsan:
	@$(MAKE) --no-print-directory -j$(JOBS) SANITIZE=thread build/tsan/tests/unit_tests build/tsan/tests/system_tests
	@$(SAN_ENV) build/tsan/tests/unit_tests --gtest_filter='$(TSAN_UNIT_FILTER)' && \
	  $(SAN_ENV) GTEST_FILTER='-$(TSAN_SYSTEM_SKIP)' tests/run_suites.sh build/tsan/tests/system_tests

# Debian 12's clang 14 cannot compile libstdc++ 12's <expected>; clang 16 can.
DEB_ALL += clang-16 libclang-rt-16-dev
FUZZ_CXX ?= clang++-16
FUZZ_SECONDS ?= 300
FUZZ_TIMEOUT ?= 10
FUZZ_JOBS ?= 1
FUZZ_SRC := $(wildcard tests/fuzz/*_fuzz.cpp)
FUZZ_BINS := $(patsubst tests/fuzz/%.cpp,$(BUILD)/fuzz/%,$(FUZZ_SRC))
# Each target links only the sources it exercises (a whole instrumented build
# is long on a shared machine); the reconstruction needs all of core/.
FUZZ_IMAGE := core/image_io.cpp core/atomic_file.cpp core/error.cpp core/frame.cpp
FUZZ_DEPS_control_protocol := daemon/control_protocol.cpp daemon/control_server.cpp core/error.cpp
FUZZ_DEPS_config := $(CONFIG_SRC) core/error.cpp
FUZZ_DEPS_recording_json := core/recording.cpp $(FUZZ_IMAGE)
FUZZ_DEPS_image_decode := $(FUZZ_IMAGE)
FUZZ_DEPS_pixel_formats := hal/pixel_formats.cpp $(FUZZ_IMAGE)
FUZZ_DEPS_reconstruct := $(CORE_SRC)
FUZZ_DEPS_make_seeds := core/recording.cpp $(FUZZ_IMAGE)
FUZZ_LIBS := $(OPENCV_LIBS) $(OPENMESH_LIBS) $(call pkg_libs,libpng libturbojpeg tomlplusplus) -lpthread
define fuzz_rule
$(BUILD)/fuzz/$(1): $(BUILD)/obj/tests/fuzz/$(1).o $(call obj,$(FUZZ_DEPS_$(1:_fuzz=)))
	@mkdir -p $$(@D)
	@$$(if $$(Q),echo "  LD      $$@")
	$$(Q)$$(CXX) $$(LDFLAGS_ALL) $(if $(filter make_seeds,$(1)),,-fsanitize=fuzzer) -o $$@ $$^ $$(FUZZ_LIBS)
endef
$(foreach t,$(patsubst tests/fuzz/%.cpp,%,$(FUZZ_SRC)) make_seeds,$(eval $(call fuzz_rule,$(t))))
# FUZZ_TARGETS=control_protocol,config ... builds and runs only those.
FUZZ_TARGETS ?=
fuzz-build: $(if $(FUZZ_TARGETS),$(foreach t,$(subst $(rel_comma), ,$(FUZZ_TARGETS)),$(BUILD)/fuzz/$(t)_fuzz),$(FUZZ_BINS)) $(BUILD)/fuzz/make_seeds
fuzz:
	@command -v $(FUZZ_CXX) >/dev/null || { echo "fuzz: $(FUZZ_CXX) not found: apt-get install clang-16 libclang-rt-16-dev"; exit 1; }
	@$(MAKE) --no-print-directory -j$(JOBS) CXX=$(FUZZ_CXX) SANITIZE=fuzzer-no-link,address,undefined FUZZ_TARGETS=$(FUZZ_TARGETS) fuzz-build
	@$(MAKE) --no-print-directory -j$(JOBS) $(BIN_CLI)
	@tests/fuzz/run.sh build/fuzz $(BIN_CLI) $(FUZZ_SECONDS) $(FUZZ_TIMEOUT) $(FUZZ_JOBS) $(FUZZ_TARGETS)

SOAK_CAPTURES ?= 2000
SOAK_LEAK_CAPTURES ?= 50
# The leak check's daemon: the normal build's objects relinked with the
# standalone LeakSanitizer (-fsanitize=leak only replaces malloc, so nothing
# is recompiled; a whole ASan build is an hour on a shared 2-core machine).
SOAK_LEAK_DAEMON := $(BUILD)/lsan/boothscand
$(SOAK_LEAK_DAEMON): $(call obj,$(DAEMON_MAIN)) $(ALL_LIBS)
	@mkdir -p $(@D)
	@$(if $(Q),echo "  LD      $@")
	$(Q)$(CXX) $(LDFLAGS_ALL) -fsanitize=leak -o $@ $(call obj,$(DAEMON_MAIN)) $(ALL_LIBS) $(LINK_LIBS)
soak:
	@$(MAKE) --no-print-directory -j$(JOBS) $(BIN_CLI) $(BIN_DAEMON) $(SOAK_LEAK_DAEMON)
	@tests/soak/soak.sh $(BUILD) $(SOAK_CAPTURES) $(SOAK_LEAK_DAEMON) $(SOAK_LEAK_CAPTURES)
# ---------------------------------------------------------------- end reliability

-include $(shell find $(BUILD)/obj -name '*.d' 2>/dev/null)
