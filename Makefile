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

PDE_WARN := -std=c11 -Wall -Wextra -Wshadow -Wconversion -Wdouble-promotion -Werror
PDE_INC := -Ipdecore/include
HOSTED_WARN := -std=c11 -Wall -Wextra -Wshadow -Werror -Wno-format-truncation -D_DEFAULT_SOURCE -D_FILE_OFFSET_BITS=64
HOSTED_INC := -Ipdecore/include -Ihal/include -Ihost-sim/include -Ifirmware/include
HOSTED_LIBS := -lcjson -lpng -lm
TEST_CFLAGS := -std=c11 -Wall -Wextra -Werror -Wno-unused-parameter -Itests -D_DEFAULT_SOURCE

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

CROSS_TARGETS := cortex-m0plus cortex-m4f rv32imac aarch64-linux
HOST_CFGS := host-double host-float
SAN_CFGS := san-double san-float

cfgdir = $(if $(filter $(CROSS_TARGETS),$(1)),$(B)/cross/$(1),$(B)/$(1))

# pdecore library of one configuration: $(call pdecore_lib,cfg)
define pdecore_lib
$(call cfgdir,$(1))/obj/%.o: pdecore/src/%.c | deps
	@mkdir -p $$(@D)
	$$(call say,CC [$(1)] $$<)$$(CFG_$(1)_CC) $$(PDE_WARN) $$(CFG_$(1)_FLAGS) $$(PDE_INC) -MMD -MP -c $$< -o $$@
$(call cfgdir,$(1))/libpdecore.a: $(patsubst pdecore/src/%.c,$(call cfgdir,$(1))/obj/%.o,$(PDE_SRC))
	@rm -f $$@
	$$(Q)$$(if $$(filter aarch64-linux,$(1)),aarch64-linux-gnu-ar,$$(if $$(filter cortex-%,$(1)),arm-none-eabi-ar,$$(if $$(filter rv32%,$(1)),riscv64-unknown-elf-ar,ar))) rcs $$@ $$^
-include $(patsubst pdecore/src/%.c,$(call cfgdir,$(1))/obj/%.d,$(PDE_SRC))
endef
$(foreach c,$(HOST_CFGS) $(SAN_CFGS) $(CROSS_TARGETS),$(eval $(call pdecore_lib,$(c))))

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

hosted_objs = $(patsubst %.c,$(B)/hosted/$(1)/%.o,$(FW_SRC) $(SIM_SRC) $(HAL_SRC))
HOSTED_OBJS := $(call hosted_objs,obj)
HOSTED_SAN_OBJS := $(call hosted_objs,san)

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

# ---- targets ----------------------------------------------------------------------------
.PHONY: all deps test sanitize cross size test-cortex-m test-aarch64 check-symbols bench \
        demo accuracy clean help

all: $(B)/host-double/libpdecore.a $(B)/host-float/libpdecore.a $(PROGRAMS)

deps:
	@scripts/deps.sh

HOST_PDE_TEST_BINS := $(foreach c,$(HOST_CFGS),$(addprefix $(B)/$(c)/tests/,$(PDE_TEST_NAMES)))
SAN_PDE_TEST_BINS := $(foreach c,$(SAN_CFGS),$(addprefix $(B)/$(c)/tests/,$(PDE_TEST_NAMES)))

test: all $(HOST_PDE_TEST_BINS) $(HOSTED_TEST_BINS) check-symbols
	@scripts/run-tests.sh "host" $(HOST_PDE_TEST_BINS) $(HOSTED_TEST_BINS)

sanitize: $(SAN_PDE_TEST_BINS) $(HOSTED_SAN_TEST_BINS)
	@ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  scripts/run-tests.sh "sanitize" $^

cross: $(foreach t,$(CROSS_TARGETS),$(B)/cross/$(t)/libpdecore.a)

size: cross
	@scripts/size.sh $(CROSS_TARGETS)

check-symbols: cross
	@scripts/check-symbols.sh $(B)/cross $(notdir $(PDE_FX_SRC:.c=.o))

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

test-cortex-m: $(CM4F_ELFS) $(CM0_ELFS) | deps
	@scripts/run-tests.sh --wrap "$(QEMU_M)" --machine mps2-an386 "cortex-m4f" $(CM4F_ELFS)
	@$(if $(CM0_ELFS),scripts/run-tests.sh --wrap "$(QEMU_M)" --machine mps2-an385 "cortex-m0plus" $(CM0_ELFS),true)

test-aarch64: $(A64_BINS) | deps
	@scripts/run-tests.sh --wrap "qemu-aarch64" "aarch64" $(A64_BINS)

# ---- benchmarks, demo, accuracy ----------------------------------------------------------
BENCH_BINS := $(patsubst bench/%.c,$(B)/bench/%,$(BENCH_SRC))
$(B)/bench/%: bench/%.c $(HOSTED_OBJS) $(B)/host-double/libpdecore.a $(B)/host-float/libpdecore.a
	@mkdir -p $(@D)
	$(call say,BENCH $@)$(HOSTCC) -O2 -g -std=c11 -Wall -Wextra -D_DEFAULT_SOURCE $(HOSTED_INC) -Ibench $< -o $@ \
	  $(HOSTED_OBJS) $(B)/host-double/libpdecore.a $(HOSTED_LIBS)

# bench_decode again in the device's precision (pdecore float; it links no hosted module)
BENCH_BINS += $(B)/bench/bench_decode_float
$(B)/bench/bench_decode_float: bench/bench_decode.c $(B)/host-float/libpdecore.a
	@mkdir -p $(@D)
	$(call say,BENCH $@)$(HOSTCC) -O2 -g -std=c11 -Wall -Wextra -D_DEFAULT_SOURCE -DPDE_REAL_FLOAT $(HOSTED_INC) -Ibench $< -o $@ \
	  $(B)/host-float/libpdecore.a -lm

bench: $(BENCH_BINS) $(PROGRAMS)
	@for b in $(BENCH_BINS); do $$b || exit 1; done

demo: all
	@scripts/demo.sh

# a report, not a timed test (a few minutes); ACCURACY_FLAGS=--quick for the short form.
# Then the operating envelope under hand motion at the real-camera level and the short
# sequences' table (tens of minutes: every frame of a moving capture is its own pose);
# ENVELOPE_FLAGS, SEQTABLE_FLAGS (e.g. --quick) pass options to them
accuracy: $(B)/bin/accuracy $(B)/bin/envelope $(B)/bin/seqtable
	@$(B)/bin/accuracy --jobs 2 --markdown $(B)/accuracy.md $(ACCURACY_FLAGS)
	@$(B)/bin/envelope --jobs 2 --markdown $(B)/envelope.md $(ENVELOPE_FLAGS)
	@$(B)/bin/seqtable --jobs 2 --markdown $(B)/sequences.md $(SEQTABLE_FLAGS)

clean:
	rm -rf $(B)

help:
	@echo "make            host build (build/bin/)"
	@echo "make test       every host test (pdecore in double and float) and the symbol checks"
	@echo "make demo       render a sample capture and measure it through the simulated HAL"
	@echo "make sanitize   host tests under AddressSanitizer and UBSan"
	@echo "make cross      pdecore for $(CROSS_TARGETS)"
	@echo "make size       pdecore's code and data size per cross target"
	@echo "make test-cortex-m  pdecore tests on QEMU mps2-an386 (M4F) and fixed-point on mps2-an385 (M0+ code)"
	@echo "make test-aarch64   pdecore tests (float) under qemu-aarch64"
	@echo "make bench      benchmarks (JSON lines; a report, not a test)"
	@echo "make accuracy   the accuracy tables over host-sim's suite, the operating envelope and the"
	@echo "                short sequences' table (build/accuracy.md, envelope.md, sequences.md)"
