# WoundScan: one entry point for every build, test, benchmark and cross build.
# `make help` lists the targets. Sources are found by wildcard, so adding a module
# means adding files, not editing this file:
#   pdecore/src/*.c          -> libpdecore.a (every configuration below)
#   pdecore/src/*_fx.c       the fixed-point kernels (checked for soft-float calls)
#   hal/src/*.c              -> libhal.a      (host, Linux)
#   host-sim/src/*.c         -> libsim.a
#   firmware/src/*.c         -> libfw.a
#   firmware/woundscan.c, host-sim/woundsim.c  -> build/bin/
#   tests/pdecore/test_*.c   pdecore unit tests: host double+float, Cortex-M4F, aarch64
#   tests/pdecore/test_*_fx.c  also built for Cortex-M0+
#   tests/{hal,sim,firmware}/test_*.c  host tests of the hosted modules
#   tests/fixtures/*.h       test scenes and captures made by code, shared by tests and benches (-I)
#   bench/bench_*.c          benchmarks (make bench)

SHELL := /bin/bash
# V=1 shows every command
Q := $(if $(V),,@)
say = $(if $(V),,@echo '  $(1)';)
.SUFFIXES:
.DELETE_ON_ERROR:

B := build
HOSTCC ?= gcc
HOSTCXX ?= g++

PDE_WARN := -std=c11 -Wall -Wextra -Wshadow -Wconversion -Wdouble-promotion -Wvla -Werror
PDE_INC := -Ipdecore/include
HOSTED_WARN := -std=c11 -Wall -Wextra -Wshadow -Werror -Wno-format-truncation -D_DEFAULT_SOURCE -D_FILE_OFFSET_BITS=64
HOSTED_INC := -Ipdecore/include -Ihal/include -Ihost-sim/include -Ifirmware/include -Ibench \
              $(shell pkg-config --cflags freetype2 2>/dev/null || echo -I/usr/include/freetype2)
HOSTED_LIBS := -lcjson -lpng -lsqlite3 -lfreetype -lm
# optional Linux libraries, found by pkg-config: libdrm (the DRM projector), libcamera
# (the C++ shim in hal/src/libcamera/; the rest of the build needs no C++ compiler)
DRM_CFLAGS := $(shell pkg-config --cflags libdrm 2>/dev/null)
DRM_LIBS := $(shell pkg-config --libs libdrm 2>/dev/null)
ifneq ($(DRM_LIBS),)
HOSTED_INC += -DHAVE_LIBDRM $(DRM_CFLAGS)
HOSTED_LIBS += $(DRM_LIBS)
endif
TEST_CFLAGS := -std=c11 -Wall -Wextra -Werror -Wno-unused-parameter -Itests -Itests/fixtures -D_DEFAULT_SOURCE

PDE_SRC := $(sort $(wildcard pdecore/src/*.c))
PDE_FX_SRC := $(filter %_fx.c,$(PDE_SRC))
PDE_TESTS := $(sort $(wildcard tests/pdecore/test_*.c))
PDE_FX_TESTS := $(filter %_fx.c,$(PDE_TESTS))
HAL_SRC := $(sort $(wildcard hal/src/*.c))
SIM_SRC := $(sort $(wildcard host-sim/src/*.c))
FW_SRC := $(sort $(wildcard firmware/src/*.c))
HOSTED_TESTS := $(sort $(wildcard tests/hal/test_*.c tests/sim/test_*.c tests/firmware/test_*.c))
BENCH_SRC := $(sort $(wildcard bench/bench_*.c))
TOOL_SRC := $(sort $(wildcard tools/*.c))
PROGRAMS := $(if $(wildcard firmware/woundscan.c),$(B)/bin/woundscan) \
            $(if $(wildcard host-sim/woundsim.c),$(B)/bin/woundsim) \
            $(patsubst tools/%.c,$(B)/bin/%,$(TOOL_SRC))
# the OpenCV peer harness (tools/opencv_peer.cpp, C++), only when pkg-config finds opencv4
OPENCV_LIBS := $(shell pkg-config --libs opencv4 2>/dev/null)
OPENCV_CFLAGS := $(shell pkg-config --cflags opencv4 2>/dev/null)
PROGRAMS += $(if $(OPENCV_LIBS),$(B)/bin/opencv_peer)

# ---- configurations of pdecore -------------------------------------------------------
# name, compiler, flags
CFG_host-double_CC := $(HOSTCC)
CFG_host-double_FLAGS := -O2 -g -fno-math-errno
CFG_host-float_CC := $(HOSTCC)
CFG_host-float_FLAGS := -O2 -g -fno-math-errno -DPDE_REAL_FLOAT
SAN := -O1 -g -fno-math-errno -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
CFG_san-double_CC := $(HOSTCC)
CFG_san-double_FLAGS := $(SAN)
CFG_san-float_CC := $(HOSTCC)
CFG_san-float_FLAGS := $(SAN) -DPDE_REAL_FLOAT
CROSS_COMMON := -Os -g -ffunction-sections -fdata-sections -fno-math-errno -DPDE_REAL_FLOAT
CFG_cortex-m0plus_CC := arm-none-eabi-gcc
CFG_cortex-m0plus_FLAGS := $(CROSS_COMMON) -mcpu=cortex-m0plus -mthumb -mfloat-abi=soft
CFG_cortex-m4f_CC := arm-none-eabi-gcc
CFG_cortex-m4f_FLAGS := $(CROSS_COMMON) -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
CFG_rv32imac_CC := riscv64-unknown-elf-gcc
CFG_rv32imac_FLAGS := $(CROSS_COMMON) -march=rv32imac -mabi=ilp32 -ffreestanding
CFG_aarch64-linux_CC := aarch64-linux-gnu-gcc
CFG_aarch64-linux_FLAGS := -O2 -g -fno-math-errno -DPDE_REAL_FLOAT

# the fuzzers' pdecore (clang, libFuzzer's coverage; sl_fx.c's scalar path, and clang's
# extra warnings are not errors here: the gcc builds hold the line)
FUZZ_SAN := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
CFG_fuzz-double_CC := clang
CFG_fuzz-double_FLAGS := -O1 -g -fno-math-errno -DSL_NO_SIMD -Wno-error -fsanitize=fuzzer-no-link $(FUZZ_SAN)
CFG_fuzz-float_CC := clang
CFG_fuzz-float_FLAGS := $(CFG_fuzz-double_FLAGS) -DPDE_REAL_FLOAT

CROSS_TARGETS := cortex-m0plus cortex-m4f rv32imac aarch64-linux
# pdecore's stack on the Cortex-M targets: per function (.su) and the call graph (.ci) beside
# each object, read by scripts/stack.py (make size, and the header bounds' check in make test)
PDE_STACK_FLAGS := -fstack-usage -fcallgraph-info=su
HOST_CFGS := host-double host-float
SAN_CFGS := san-double san-float
# the whole firmware on the handheld's aarch64 Linux SoC: pdecore in double, like the host's
CFG_a64-double_CC := aarch64-linux-gnu-gcc
CFG_a64-double_FLAGS := -O2 -g -fno-math-errno
FUZZ_CFGS := fuzz-double fuzz-float

cfgdir = $(if $(filter $(CROSS_TARGETS),$(1)),$(B)/cross/$(1),$(B)/$(1))

# pdecore library of one configuration: $(call pdecore_lib,cfg)
define pdecore_lib
$(call cfgdir,$(1))/obj/%.o: pdecore/src/%.c | deps
	@mkdir -p $$(@D)
	$$(call say,CC [$(1)] $$<)$$(CFG_$(1)_CC) $$(PDE_WARN) $$(CFG_$(1)_FLAGS) $$(if $$(filter cortex-%,$(1)),$$(PDE_STACK_FLAGS)) $$(PDE_INC) -MMD -MP -c $$< -o $$@
$(call cfgdir,$(1))/libpdecore.a: $(patsubst pdecore/src/%.c,$(call cfgdir,$(1))/obj/%.o,$(PDE_SRC))
	@rm -f $$@
	$$(Q)$$(if $$(filter aarch64-linux a64-double,$(1)),aarch64-linux-gnu-ar,$$(if $$(filter cortex-%,$(1)),arm-none-eabi-ar,$$(if $$(filter rv32%,$(1)),riscv64-unknown-elf-ar,ar))) rcs $$@ $$^
-include $(patsubst pdecore/src/%.c,$(call cfgdir,$(1))/obj/%.d,$(PDE_SRC))
endef
$(foreach c,$(HOST_CFGS) $(SAN_CFGS) $(FUZZ_CFGS) $(CROSS_TARGETS) a64-double,$(eval $(call pdecore_lib,$(c))))

# the call graph of an object (Cortex-M): written with the object; made again, in a
# scratch directory (the object untouched), for an object built before it was asked for
STACK_TARGETS := cortex-m0plus cortex-m4f
define pdecore_ci
$(call cfgdir,$(1))/obj/%.ci: $(call cfgdir,$(1))/obj/%.o
	$$(Q)if [ ! -f $$@ ]; then \
	  d=$$(@D)/ci-$$(*F) && mkdir -p $$$$d && \
	  $$(CFG_$(1)_CC) $$(PDE_WARN) $$(CFG_$(1)_FLAGS) $$(PDE_STACK_FLAGS) $$(PDE_INC) -c pdecore/src/$$*.c -o $$$$d/$$(*F).o && \
	  mv $$$$d/$$(*F).ci $$$$d/$$(*F).su $$(@D)/ && rm -rf $$$$d; \
	fi && touch $$@
endef
$(foreach c,$(STACK_TARGETS),$(eval $(call pdecore_ci,$(c))))
STACK_CI := $(foreach t,$(STACK_TARGETS),$(patsubst pdecore/src/%.c,$(call cfgdir,$(t))/obj/%.ci,$(PDE_SRC)))

# host pdecore tests (cmocka): $(call pdecore_host_tests,cfg)
define pdecore_host_tests
$(B)/$(1)/tests/%: tests/pdecore/%.c $(B)/$(1)/libpdecore.a tests/testkit.h
	@mkdir -p $$(@D)
	$$(call say,TEST [$(1)] $$@)$$(CFG_$(1)_CC) $$(TEST_CFLAGS) -MMD -MP $$(filter-out -O2 -O1,$$(CFG_$(1)_FLAGS)) -O1 $$(PDE_INC) $$< -o $$@ $(B)/$(1)/libpdecore.a -lcmocka -lm
endef
$(foreach c,$(HOST_CFGS) $(SAN_CFGS),$(eval $(call pdecore_host_tests,$(c))))

PDE_TEST_NAMES := $(patsubst tests/pdecore/%.c,%,$(PDE_TESTS))
PDE_FX_TEST_NAMES := $(patsubst tests/pdecore/%.c,%,$(PDE_FX_TESTS))

# ---- hosted modules (Linux: hal, host-sim, firmware) over the host double pdecore ----
HOSTED_CFLAGS := -O2 -g $(HOSTED_WARN) $(HOSTED_INC)
$(B)/hosted/obj/%.o: %.c | deps
	@mkdir -p $(@D)
	$(call say,CC [hosted] $<)$(HOSTCC) $(HOSTED_CFLAGS) -MMD -MP -c $< -o $@
$(B)/hosted/san/%.o: %.c | deps
	@mkdir -p $(@D)
	$(call say,CC [hosted-san] $<)$(HOSTCC) $(filter-out -O2,$(HOSTED_CFLAGS)) $(SAN) -MMD -MP -c $< -o $@
-include $(shell find $(B) -name '*.d' 2>/dev/null)

# the libcamera shim (C++17), when pkg-config finds libcamera
LIBCAMERA_LIBS := $(shell pkg-config --libs libcamera 2>/dev/null)
ifneq ($(LIBCAMERA_LIBS),)
LIBCAMERA_CFLAGS := $(shell pkg-config --cflags libcamera)
# The shim is its own shared object, loaded by hal/src/libcamera_dl.c on the first call of
# hal/libcamera.h: a program that never opens a libcamera camera does not load libcamera
# (about 20 ms of CPU a process start). Its place: lib/ beside bin/ (and, for the tests'
# programs, this build's lib/, HAL_LCSHIM_BUILD_DIR).
HOSTED_CFLAGS += -DHAVE_LIBCAMERA -DHAL_LCSHIM_BUILD_DIR='"$(abspath $(B))/lib"'
HOSTED_LIBS += -ldl
LIBCAMERA_SO := $(B)/lib/libwoundscan-libcamera.so
CXX_FLAGS := -std=c++17 -Wall -Wextra -Werror $(HOSTED_INC) $(LIBCAMERA_CFLAGS) -MMD -MP
$(B)/hosted/pic/%.o: %.cpp | deps
	@mkdir -p $(@D)
	$(call say,CXX [hosted-pic] $<)$(HOSTCXX) -O2 -g -fPIC -fvisibility=hidden $(CXX_FLAGS) -c $< -o $@
$(B)/hosted/pic/%.o: %.c | deps
	@mkdir -p $(@D)
	$(call say,CC [hosted-pic] $<)$(HOSTCC) $(HOSTED_CFLAGS) -fPIC -fvisibility=hidden -MMD -MP -c $< -o $@
$(LIBCAMERA_SO): $(B)/hosted/pic/hal/src/libcamera/shim.o $(B)/hosted/pic/hal/src/hal.o
	@mkdir -p $(@D)
	$(call say,LINK $@)$(HOSTCXX) -shared -Wl,--no-undefined -o $@ $^ $(LIBCAMERA_LIBS) -lpthread
endif
hosted_objs = $(patsubst %.c,$(B)/hosted/$(1)/%.o,$(FW_SRC) $(SIM_SRC) $(HAL_SRC))
# the same modules without the optional Linux libraries (libcamera's C++ shim, libdrm):
# the fuzz build (clang) and the aarch64 build (Debian's arm64 libraries) use these
portable_objs = $(patsubst %.c,$(B)/hosted/$(1)/%.o,$(FW_SRC) $(SIM_SRC) $(HAL_SRC))
PORTABLE_CFLAGS = $(filter-out -DHAVE_LIBCAMERA -DHAVE_LIBDRM $(DRM_CFLAGS),$(HOSTED_CFLAGS))
PORTABLE_INC = $(filter-out -DHAVE_LIBDRM $(DRM_CFLAGS),$(HOSTED_INC))
PORTABLE_LIBS = $(filter-out $(DRM_LIBS) $(LIBCAMERA_LIBS) -lstdc++ -lpthread,$(HOSTED_LIBS))
HOSTED_OBJS := $(call hosted_objs,obj)
HOSTED_SAN_OBJS := $(call hosted_objs,san)
# whatever links the hosted modules finds the libcamera shim built (order only)
$(HOSTED_OBJS) $(HOSTED_SAN_OBJS): | $(LIBCAMERA_SO)

$(B)/bin/woundscan: $(B)/hosted/obj/firmware/woundscan.o $(HOSTED_OBJS) $(B)/host-double/libpdecore.a
	@mkdir -p $(@D)
	$(call say,LINK $@)$(HOSTCC) -o $@ $^ $(HOSTED_LIBS)
$(B)/bin/woundsim: $(B)/hosted/obj/host-sim/woundsim.o $(HOSTED_OBJS) $(B)/host-double/libpdecore.a
	@mkdir -p $(@D)
	$(call say,LINK $@)$(HOSTCC) -o $@ $^ $(HOSTED_LIBS)
# tools/NAME.c -> build/bin/NAME (host programs over the hosted modules, like the benchmarks)
$(B)/bin/%: $(B)/hosted/obj/tools/%.o $(HOSTED_OBJS) $(B)/host-double/libpdecore.a
	@mkdir -p $(@D)
	$(call say,LINK $@)$(HOSTCC) -o $@ $^ $(HOSTED_LIBS)

HOSTED_TEST_BINS := $(patsubst tests/%.c,$(B)/hosted/tests/%,$(HOSTED_TESTS))
HOSTED_SAN_TEST_BINS := $(patsubst tests/%.c,$(B)/hosted/san-tests/%,$(HOSTED_TESTS))
$(B)/hosted/tests/%: tests/%.c $(HOSTED_OBJS) $(B)/host-double/libpdecore.a tests/testkit.h
	@mkdir -p $(@D)
	$(call say,TEST $@)$(HOSTCC) $(TEST_CFLAGS) -MMD -MP -O1 -g $(HOSTED_INC) $< -o $@ $(HOSTED_OBJS) $(B)/host-double/libpdecore.a -lcmocka $(HOSTED_LIBS)
$(B)/hosted/san-tests/%: tests/%.c $(HOSTED_SAN_OBJS) $(B)/san-double/libpdecore.a tests/testkit.h
	@mkdir -p $(@D)
	$(call say,TEST $@)$(HOSTCC) $(TEST_CFLAGS) -MMD -MP $(SAN) $(HOSTED_INC) $< -o $@ $(HOSTED_SAN_OBJS) $(B)/san-double/libpdecore.a -lcmocka $(HOSTED_LIBS)

# ---- fuzzing: libFuzzer targets tests/fuzz/fuzz_*.c (clang, ASan + UBSan) -----------------
# Seeds come from code: a capture the simulator renders, and tests/fuzz/seeds.c.
FUZZ_S ?= 600
FUZZ_TARGETS := $(patsubst tests/fuzz/fuzz_%.c,%,$(sort $(wildcard tests/fuzz/fuzz_*.c))) record-float
FUZZ_BINS := $(addprefix $(B)/fuzz/fuzz_,$(FUZZ_TARGETS))
FUZZ_HOSTED_OBJS := $(call portable_objs,fuzz)
FUZZ_CFLAGS := -O1 -g $(filter-out -Wno-format-truncation,$(HOSTED_WARN)) $(PORTABLE_INC) -Ihal/src $(FUZZ_SAN)
$(B)/hosted/fuzz/%.o: %.c | deps
	@mkdir -p $(@D)
	$(call say,CC [fuzz] $<)clang $(FUZZ_CFLAGS) -fsanitize=fuzzer-no-link -MMD -MP -c $< -o $@
$(B)/hosted/fuzz/libhosted.a: $(FUZZ_HOSTED_OBJS)
	@rm -f $@
	$(Q)ar rcs $@ $^
$(B)/fuzz/fuzz_%: tests/fuzz/fuzz_%.c tests/fuzz/fuzzkit.h $(B)/hosted/fuzz/libhosted.a $(B)/fuzz-double/libpdecore.a
	@mkdir -p $(@D)
	$(call say,FUZZ $@)clang $(FUZZ_CFLAGS) -fsanitize=fuzzer $< -o $@ $(B)/hosted/fuzz/libhosted.a \
	  $(B)/fuzz-double/libpdecore.a $(PORTABLE_LIBS)
$(B)/fuzz/fuzz_record-float: tests/fuzz/fuzz_record.c tests/fuzz/fuzzkit.h $(B)/fuzz-float/libpdecore.a
	@mkdir -p $(@D)
	$(call say,FUZZ $@)clang $(FUZZ_CFLAGS) -DPDE_REAL_FLOAT -fsanitize=fuzzer $< -o $@ $(B)/fuzz-float/libpdecore.a -lm
$(B)/bin/fuzz-seeds: $(B)/hosted/obj/tests/fuzz/seeds.o $(HOSTED_OBJS) $(B)/host-double/libpdecore.a
	@mkdir -p $(@D)
	$(call say,LINK $@)$(HOSTCC) -o $@ $^ $(HOSTED_LIBS)
$(B)/fuzz/seeds/.stamp: $(B)/bin/woundsim $(B)/bin/fuzz-seeds
	@rm -rf $(B)/fuzz/capture $(B)/fuzz/seeds && mkdir -p $(B)/fuzz
	$(call say,SEEDS $(B)/fuzz/seeds)$(B)/bin/woundsim render --scene bowl-plane --out $(B)/fuzz/capture \
	  --camera-scale 0.1 --quiet && $(B)/bin/fuzz-seeds $(B)/fuzz/capture $(B)/fuzz/seeds && touch $@

# ---- targets ----------------------------------------------------------------------------
.PHONY: all deps test sanitize cross size test-cortex-m test-aarch64 check-symbols check-stack bench \
        demo accuracy reliability clean help install install-check fuzz valgrind fault-matrix store-kills \
        check-template-table

# every fuzzer for FUZZ_S seconds (default 600): "fuzz TARGET: E execs, C crashes"
fuzz: $(FUZZ_BINS) $(B)/fuzz/seeds/.stamp
	@scripts/fuzz.sh $(FUZZ_S) $(B)/fuzz $(FUZZ_TARGETS)

# memcheck over the hosted tests (the -O1 -g build of make test)
VALGRIND := valgrind --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite \
            --suppressions=scripts/valgrind.supp \
            --track-fds=no --quiet
valgrind: all $(HOSTED_TEST_BINS)
	@TEST_TIMEOUT=$${TEST_TIMEOUT:-5400} scripts/run-tests.sh --wrap "$(VALGRIND)" "valgrind" $(HOSTED_TEST_BINS)

# the memcheck CI affords (make valgrind takes most of an hour): the HAL's tests (every
# reader of files and every driver seam) and the record store's, without its crash test
# (timed kills a writer under memcheck is too slow for; STORE_KILLS=0 skips it)
VALGRIND_QUICK_BINS := $(filter $(B)/hosted/tests/hal/% $(B)/hosted/tests/firmware/test_store,$(HOSTED_TEST_BINS))
.PHONY: valgrind-quick
valgrind-quick: $(VALGRIND_QUICK_BINS)
	@STORE_KILLS=0 scripts/run-tests.sh --wrap "$(VALGRIND)" "valgrind-quick" $(VALGRIND_QUICK_BINS)

# every fault knob at three strengths through the measurement: build/fault-matrix.md
# (tools/fmatrix.h); fails on a wrong number or a refusal that does not name its cause.
# make test runs its middle strength (tests/firmware/test_faults.c)
fault-matrix: $(B)/bin/faultmatrix
	@$(B)/bin/faultmatrix --markdown $(B)/fault-matrix.md $(FAULTMATRIX_FLAGS)

# the long runs: fuzzing at full length, valgrind, the fault matrix (its table replaces
# the marked section of docs/results.md), the store's kill test
reliability: FAULTMATRIX_FLAGS += --results docs/results.md
reliability: fuzz valgrind fault-matrix store-kills

all: $(B)/host-double/libpdecore.a $(B)/host-float/libpdecore.a $(PROGRAMS)

deps:
	@scripts/deps.sh

HOST_PDE_TEST_BINS := $(foreach c,$(HOST_CFGS),$(addprefix $(B)/$(c)/tests/,$(PDE_TEST_NAMES)))
SAN_PDE_TEST_BINS := $(foreach c,$(SAN_CFGS),$(addprefix $(B)/$(c)/tests/,$(PDE_TEST_NAMES)))

test: all $(HOST_PDE_TEST_BINS) $(HOSTED_TEST_BINS) check-symbols check-stack
	@scripts/run-tests.sh "host" $(HOST_PDE_TEST_BINS) $(HOSTED_TEST_BINS)
	@scripts/test-install.sh "$(MAKE)"

sanitize: $(SAN_PDE_TEST_BINS) $(HOSTED_SAN_TEST_BINS)
	@ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  scripts/run-tests.sh "sanitize" $^

cross: $(foreach t,$(CROSS_TARGETS),$(B)/cross/$(t)/libpdecore.a)

size: cross $(STACK_CI) $(MCU_ELF)
	@scripts/size.sh $(CROSS_TARGETS)

check-symbols: cross
	@scripts/check-symbols.sh $(B)/cross $(notdir $(PDE_FX_SRC:.c=.o))

# every public function's worst call chain within its header's "Stack bound" (Cortex-M)
check-stack: cross $(STACK_CI)
	@scripts/stack.py --check --quiet $(B)/cross $(STACK_TARGETS)

# ---- emulated targets ---------------------------------------------------------------------
MINI := tests/target/minitest.c
CM_LINK := -nostartfiles --specs=rdimon.specs -T tests/target/cm.ld -Wl,--gc-sections
$(B)/cm4f-tests/%.elf: tests/pdecore/%.c $(B)/cross/cortex-m4f/libpdecore.a $(MINI) tests/target/cm_startup.c
	@mkdir -p $(@D)
	$(call say,TEST $@)arm-none-eabi-gcc $(TEST_CFLAGS) $(CFG_cortex-m4f_FLAGS) -DTESTKIT_MINI $(PDE_INC) $< $(MINI) tests/target/cm_startup.c \
	  $(B)/cross/cortex-m4f/libpdecore.a $(CM_LINK) -lm -o $@
$(B)/cm0-tests/%.elf: tests/pdecore/%.c $(B)/cross/cortex-m0plus/libpdecore.a $(MINI) tests/target/cm_startup.c
	@mkdir -p $(@D)
	$(call say,TEST $@)arm-none-eabi-gcc $(TEST_CFLAGS) $(CFG_cortex-m0plus_FLAGS) -DTESTKIT_MINI $(PDE_INC) $< $(MINI) tests/target/cm_startup.c \
	  $(B)/cross/cortex-m0plus/libpdecore.a $(CM_LINK) -lm -o $@
$(B)/a64-tests/%: tests/pdecore/%.c $(B)/cross/aarch64-linux/libpdecore.a $(MINI)
	@mkdir -p $(@D)
	$(call say,TEST $@)aarch64-linux-gnu-gcc $(TEST_CFLAGS) $(CFG_aarch64-linux_FLAGS) -DTESTKIT_MINI $(PDE_INC) $< $(MINI) \
	  $(B)/cross/aarch64-linux/libpdecore.a -static -lm -o $@

CM4F_ELFS := $(addprefix $(B)/cm4f-tests/,$(addsuffix .elf,$(PDE_TEST_NAMES)))
CM0_ELFS := $(addprefix $(B)/cm0-tests/,$(addsuffix .elf,$(PDE_FX_TEST_NAMES)))
A64_BINS := $(addprefix $(B)/a64-tests/,$(PDE_TEST_NAMES))
QEMU_M := qemu-system-arm -nographic -semihosting-config enable=on,target=native -kernel

# ---- the whole measurement on the emulated Cortex-M4F ------------------------------------
# firmware/mcu/: pdecore and a freestanding driver (newlib's semihosting for files and
# printing) in 256 KiB of flash and the board's 4 MiB of RAM. The host renders a 320x200
# capture with woundsim, measures it with the Linux firmware and writes the job
# (mcu-job); the target streams the frames from their files and measures them.
MCU_DIR := $(B)/cross/cortex-m4f
MCU_ELF := $(MCU_DIR)/measure.elf
MCU_CAPTURE := $(MCU_DIR)/measure-capture
MCU_JOB := $(MCU_DIR)/measure-job.txt
MCU_SCENE := bowl-plane
MCU_FLASH_BYTES := 262144
MCU_STACK_BYTES := 65536
$(MCU_ELF): firmware/mcu/measure_mcu.c firmware/mcu/mcu_job.h $(B)/cross/cortex-m4f/libpdecore.a \
            tests/target/cm_startup.c tests/target/cm.ld
	@mkdir -p $(@D)
	$(call say,LINK $@)arm-none-eabi-gcc -std=c11 -Wall -Wextra -Wshadow -Werror $(CFG_cortex-m4f_FLAGS) \
	  $(PDE_INC) -DMCU_JOB_PATH='"$(MCU_JOB)"' firmware/mcu/measure_mcu.c tests/target/cm_startup.c \
	  $(B)/cross/cortex-m4f/libpdecore.a $(CM_LINK) -Wl,--defsym=__flash_bytes=$(MCU_FLASH_BYTES) \
	  -Wl,--defsym=__stack_bytes=$(MCU_STACK_BYTES) -Wl,-Map=$(MCU_DIR)/measure.map -lm -o $@
$(B)/hosted/mcu/mcu-job: firmware/mcu/mcu_job.c firmware/mcu/mcu_job.h $(HOSTED_OBJS) $(B)/host-double/libpdecore.a
	@mkdir -p $(@D)
	$(call say,LINK $@)$(HOSTCC) $(HOSTED_CFLAGS) $< -o $@ $(HOSTED_OBJS) $(B)/host-double/libpdecore.a $(HOSTED_LIBS)
$(MCU_CAPTURE)/capture.json: $(B)/bin/woundsim
	$(call say,RENDER $(MCU_CAPTURE))$(B)/bin/woundsim render --scene $(MCU_SCENE) --seed 1 --camera-scale 0.25 \
	  --no-photo --quiet --out $(MCU_CAPTURE)
$(MCU_JOB): $(MCU_CAPTURE)/capture.json $(B)/hosted/mcu/mcu-job
	$(call say,JOB $@)$(B)/hosted/mcu/mcu-job $(MCU_CAPTURE) $@

test-cortex-m: $(CM4F_ELFS) $(CM0_ELFS) $(MCU_ELF) $(MCU_JOB) | deps
	@scripts/run-tests.sh --wrap "$(QEMU_M)" --machine mps2-an386 "cortex-m4f" $(CM4F_ELFS)
	@scripts/run-tests.sh --wrap "$(QEMU_M)" --machine mps2-an386 --show "^m4f" "m4f-measure" $(MCU_ELF)
	@$(if $(CM0_ELFS),scripts/run-tests.sh --wrap "$(QEMU_M)" --machine mps2-an385 "cortex-m0plus" $(CM0_ELFS),true)

# ---- the whole firmware for aarch64 Linux (hal, host-sim, firmware, the programs) ---------
# Built with aarch64-linux-gnu-gcc against Debian's multiarch arm64 libraries (scripts/deps.sh
# installs them); the end-to-end test runs under qemu-aarch64 with tests/target/minitest, its
# command-line cases through build/a64/bin/woundscan-qemu (the aarch64 woundscan under QEMU).
A64_CC := aarch64-linux-gnu-gcc
A64_QEMU := qemu-aarch64 -L /usr/aarch64-linux-gnu
A64_HOSTED_TESTS := tests/firmware/test_e2e.c
A64_OBJS := $(call portable_objs,a64)
A64_PROGRAMS := $(patsubst $(B)/bin/%,$(B)/a64/bin/%,$(filter-out %/opencv_peer,$(PROGRAMS)))
A64_HOSTED_TEST_BINS := $(patsubst tests/%.c,$(B)/a64/tests/%,$(A64_HOSTED_TESTS))
.SECONDARY: $(patsubst %.c,$(B)/hosted/a64/%.o,$(wildcard firmware/woundscan.c host-sim/woundsim.c) $(TOOL_SRC))
$(B)/hosted/a64/%.o: %.c | deps
	@mkdir -p $(@D)
	$(call say,CC [a64] $<)$(A64_CC) $(PORTABLE_CFLAGS) -MMD -MP -c $< -o $@
$(B)/a64/bin/%: $(B)/hosted/a64/firmware/%.o $(A64_OBJS) $(B)/a64-double/libpdecore.a
	@mkdir -p $(@D)
	$(call say,LINK $@)$(A64_CC) -o $@ $^ $(PORTABLE_LIBS)
$(B)/a64/bin/woundsim: $(B)/hosted/a64/host-sim/woundsim.o $(A64_OBJS) $(B)/a64-double/libpdecore.a
	@mkdir -p $(@D)
	$(call say,LINK $@)$(A64_CC) -o $@ $^ $(PORTABLE_LIBS)
$(B)/a64/bin/%: $(B)/hosted/a64/tools/%.o $(A64_OBJS) $(B)/a64-double/libpdecore.a
	@mkdir -p $(@D)
	$(call say,LINK $@)$(A64_CC) -o $@ $^ $(PORTABLE_LIBS)
$(B)/a64/bin/woundscan-qemu: $(B)/a64/bin/woundscan
	$(Q)printf '#!/bin/sh\nexec $(A64_QEMU) "$$(dirname "$$0")/woundscan" "$$@"\n' >$@ && chmod +x $@
$(B)/a64/tests/%: tests/%.c $(A64_OBJS) $(B)/a64-double/libpdecore.a $(MINI) tests/testkit.h
	@mkdir -p $(@D)
	$(call say,TEST $@)$(A64_CC) $(TEST_CFLAGS) -DTESTKIT_MINI -MMD -MP -O1 -g $(PORTABLE_INC) $< $(MINI) -o $@ \
	  $(A64_OBJS) $(B)/a64-double/libpdecore.a $(PORTABLE_LIBS)

test-aarch64: $(A64_BINS) $(A64_PROGRAMS) $(B)/a64/bin/woundscan-qemu $(A64_HOSTED_TEST_BINS) | deps
	@scripts/run-tests.sh --wrap "qemu-aarch64" "aarch64" $(A64_BINS)
	@WOUNDSCAN_BIN=$(B)/a64/bin/woundscan-qemu scripts/run-tests.sh --wrap "$(A64_QEMU)" "aarch64-firmware" $(A64_HOSTED_TEST_BINS)

# ---- install ------------------------------------------------------------------------------
# make install [PREFIX=/usr/local] [DESTDIR=]: libpdecore.a (host, double) with its headers
# and pdecore.pc, one lib/<target>/ with its own pdecore.pc per other build present
# (host-float, and the cross targets after `make cross`), the programs and their man
# pages (made from their own --help by scripts/manpage.sh).
PREFIX ?= /usr/local
DESTDIR ?=
INSTALL_PROGRAMS := $(filter %/woundscan %/woundsim,$(PROGRAMS))
MAN_PAGES := $(patsubst $(B)/bin/%,$(B)/man/%.1,$(INSTALL_PROGRAMS))
MAN_DESC_woundscan := measure a wound from a structured-light capture
MAN_DESC_woundsim := render and inspect simulated wound captures
MAN_CMDS_woundsim := render scenes suite sheet
# the flags a program built against a target's library must share with it
pc_flags = $(filter -m% -DPDE_REAL_FLOAT,$(CFG_$(1)_FLAGS))
$(B)/man/%.1: $(B)/bin/% scripts/manpage.sh
	@mkdir -p $(@D)
	$(call say,MAN $@)scripts/manpage.sh $< "$(MAN_DESC_$*)" $(MAN_CMDS_$*) > $@

install: all $(MAN_PAGES)
	@PREFIX="$(PREFIX)" DESTDIR="$(DESTDIR)" scripts/install.sh $(B) $(INSTALL_PROGRAMS) -- \
	  $(foreach t,host-float $(CROSS_TARGETS),"$(t):$(call pc_flags,$(t))")

# the installed tree in use: a program built with pkg-config alone (run by make test)
install-check: all cross $(MAN_PAGES)
	@scripts/test-install.sh "$(MAKE)"

# ---- benchmarks, demo, accuracy ----------------------------------------------------------
BENCH_BINS := $(patsubst bench/%.c,$(B)/bench/%,$(BENCH_SRC))
$(B)/bench/%: bench/%.c $(HOSTED_OBJS) $(B)/host-double/libpdecore.a $(B)/host-float/libpdecore.a
	@mkdir -p $(@D)
	$(call say,BENCH $@)$(HOSTCC) -O2 -g -std=c11 -Wall -Wextra -D_DEFAULT_SOURCE $(HOSTED_INC) -Ibench -Itests/fixtures $< -o $@ \
	  $(HOSTED_OBJS) $(B)/host-double/libpdecore.a $(HOSTED_LIBS)

# bench_decode again in the device's precision (pdecore float; it links no hosted module)
BENCH_BINS += $(B)/bench/bench_decode_float
$(B)/bench/bench_decode_float: bench/bench_decode.c $(B)/host-float/libpdecore.a
	@mkdir -p $(@D)
	$(call say,BENCH $@)$(HOSTCC) -O2 -g -std=c11 -Wall -Wextra -D_DEFAULT_SOURCE -DPDE_REAL_FLOAT $(HOSTED_INC) -Ibench -Itests/fixtures $< -o $@ \
	  $(B)/host-float/libpdecore.a -lm

ifneq ($(OPENCV_LIBS),)
$(B)/bin/opencv_peer: tools/opencv_peer.cpp $(HOSTED_OBJS) $(B)/host-double/libpdecore.a
	@mkdir -p $(@D)
	$(call say,CXX $@)$(HOSTCXX) -O2 -g -std=c++17 -Wall -Wextra $(HOSTED_INC) $(OPENCV_CFLAGS) $< -o $@ \
	  $(HOSTED_OBJS) $(B)/host-double/libpdecore.a $(OPENCV_LIBS) $(HOSTED_LIBS) -lstdc++
endif

# bench_speed again in the device's precision
BENCH_BINS += $(B)/bench/bench_speed_float
$(B)/bench/bench_speed_float: bench/bench_speed.c $(B)/host-float/libpdecore.a
	@mkdir -p $(@D)
	$(call say,BENCH $@)$(HOSTCC) -O2 -g -std=c11 -Wall -Wextra -D_DEFAULT_SOURCE -DPDE_REAL_FLOAT $(HOSTED_INC) -Ibench -Itests/fixtures $< -o $@ \
	  $(B)/host-float/libpdecore.a -lm

bench: $(BENCH_BINS) $(PROGRAMS)
	@for b in $(BENCH_BINS); do $$b || exit 1; done

demo: all
	@scripts/demo.sh

# a report, not a timed test (a few minutes); ACCURACY_FLAGS=--quick for the short form.
# Then the shape forecast one visit ahead on host-sim's healing series (FORECAST_FLAGS).
# Then the operating envelope under hand motion at the real-camera level and the short
# sequences' table (tens of minutes: every frame of a moving capture is its own pose);
# ENVELOPE_FLAGS, SEQTABLE_FLAGS (e.g. --quick) pass options to them
accuracy: $(B)/bin/accuracy $(B)/bin/envelope $(B)/bin/seqtable $(B)/bin/forecast_eval
	@$(B)/bin/accuracy --jobs 2 --markdown $(B)/accuracy.md $(ACCURACY_FLAGS)
	@$(B)/bin/forecast_eval --markdown $(B)/forecast.md $(FORECAST_FLAGS)
	@$(B)/bin/envelope --jobs 2 --markdown $(B)/envelope.md $(ENVELOPE_FLAGS)
	@$(B)/bin/seqtable --jobs 2 --markdown $(B)/sequences.md $(SEQTABLE_FLAGS)

# the PDE templates' table in the tree (pdecore/src/template_table.h) against the one
# tools/templatefit derives from host-sim's template library now (about a minute)
check-template-table: $(B)/bin/templatefit
	@$(B)/bin/templatefit --quiet --check pdecore/src/template_table.h

# the record store's crash test at full length (make test runs a short form of it)
store-kills: $(B)/hosted/tests/firmware/test_store
	@STORE_KILLS=$${STORE_KILLS:-250} scripts/run-tests.sh "reliability" $<

clean:
	rm -rf $(B)

help:
	@echo "make            host build (build/bin/)"
	@echo "make test       every host test (pdecore in double and float), the symbol and stack checks"
	@echo "make demo       render a sample capture and measure it through the simulated HAL; a healing series"
	@echo "make sanitize   host tests under AddressSanitizer and UBSan"
	@echo "make cross      pdecore for $(CROSS_TARGETS)"
	@echo "make size       pdecore's size per cross target and module, the M4F measurement image's flash"
	@echo "                and RAM, each public function's worst stack chain (Cortex-M)"
	@echo "make test-cortex-m  pdecore tests on QEMU mps2-an386 (M4F) and fixed-point on mps2-an385 (M0+ code);"
	@echo "                a whole measurement of a 320x200 sim capture on the M4F against the host's"
	@echo "make test-aarch64   pdecore tests (float) under qemu-aarch64; the whole firmware built for"
	@echo "                    aarch64 Linux (build/a64/bin/) and its end-to-end test under qemu-aarch64"
	@echo "make bench      benchmarks (JSON lines; a report, not a test)"
	@echo "make accuracy   the accuracy tables over host-sim's suite, the operating envelope and the"
	@echo "                short sequences' table (build/accuracy.md, envelope.md, sequences.md)"
	@echo "make check-template-table  the templates' fitted table in the tree against tools/templatefit's"
	@echo "make install    PREFIX=/usr/local DESTDIR=: libpdecore.a, headers, pdecore.pc (one per"
	@echo "                built target under lib/TARGET/), woundscan, woundsim and their man pages"
	@echo "make fuzz       every libFuzzer target for FUZZ_S seconds (default 600; CI: 60)"
	@echo "make valgrind   the hosted tests under valgrind's memcheck"
	@echo "make valgrind-quick  memcheck over the HAL tests and the record store's (CI's subset, STORE_KILLS=0)"
	@echo "make fault-matrix  every fault knob at three strengths through the measurement (build/fault-matrix.md); fails on a wrong number or an unnamed cause"
	@echo "make reliability  the long runs: make fuzz (600 s a target), make valgrind, make fault-matrix (its table into docs/results.md), the record store's crash test (250 SIGKILLs of a writer, STORE_KILLS=N)"
