# epac — top-level build.  Every job a user has is one target; see README.md.
#
#   make sil      build the firmware and the SIL harness, run the paper's two
#                 simulations in every controller mode, print a table
#   make test     every test: C unit/SIL tests (plain and ASan+UBSan), the
#                 Unity self-test, the Cortex-M4F cross build, the Python tests
#   make bench    SIL speed and ns per compensator step (figures, no verdict)
#   make mc       the robust mode's Monte Carlo against the paper's (1000 plants)
#   make compare  every control mode side by side on the same runs, best PI by a
#                 k_i sweep, and a 1000-plant Monte Carlo: one table
#   make firmware host and (when the toolchain is present) Cortex-M4F libraries
#   make size     flash and RAM of the Cortex-M4F firmware library and of the linked
#                 STM32F405 image
#   make image    the STM32F405 image build/stm32f405/epac.{elf,hex,bin,map}
#   make bench-mcu instructions per compensator step / drive tick, counted in QEMU
#
# UNITY_DIR=/path/to/Unity uses a real ThrowTheSwitch Unity checkout (v2.6/2.7)
# instead of the small compatible implementation in tests/unity/.

SHELL := /bin/bash
.DEFAULT_GOAL := all

CC      ?= cc
ARM_CC  ?= arm-none-eabi-gcc
ARM_AR  ?= arm-none-eabi-ar
ARM_SIZE ?= arm-none-eabi-size
PYTHON  ?= python3

BUILD   := build
VENV    := .venv

WARN    := -Wall -Wextra -Werror -Wconversion -Wdouble-promotion -Wshadow \
           -Wstrict-prototypes -Wmissing-prototypes -Wpedantic
CSTD    := -std=c11
GEN_DIR := $(BUILD)/gen
# the core sees its own headers and the generated codec only (the HAL
# contract is firmware/include/epac/epac_hal.h); ports also see hal/
INC_FW  := -Ifirmware/include -I$(GEN_DIR)
INC_PORT := $(INC_FW) -Ihal
INC_SIL := $(INC_PORT) -Isil

# -fPIC: the host objects also make the SIL's shared library for Python
# (libepacsil.so), the very objects epac-sil links; -fno-semantic-interposition
# keeps the compiler's inlining as without -fPIC.
HOST_CFLAGS := $(CSTD) $(WARN) -O3 -g -fno-fast-math -fPIC -fno-semantic-interposition
ASAN_CFLAGS := $(CSTD) $(WARN) -O1 -g -fno-omit-frame-pointer \
               -fsanitize=address,undefined -fno-sanitize-recover=all
ASAN_LDFLAGS := -fsanitize=address,undefined

ARM_CFLAGS := $(CSTD) $(WARN) -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 \
              -mfloat-abi=hard -Os -ffunction-sections -fdata-sections

# The CAN codec is generated from the DBC by cantools at build time (never
# edited, never committed): build/gen/epac_can.{c,h}.
CODEC_SRC := $(GEN_DIR)/epac_can.c
CODEC_HDR := $(GEN_DIR)/epac_can.h
# ... and the signal ranges as C constants (tools/dbc-limits)
LIMITS_HDR := $(GEN_DIR)/epac_can_limits.h
FW_SRC  := $(sort $(wildcard firmware/src/*.c)) $(CODEC_SRC)
SIL_SRC := $(filter-out sil/sil_main.c sil/sil_bench.c sil/sil_mc_main.c,$(sort $(wildcard sil/*.c))) \
           hal/pil/epac_pil_link.c

# ---- Unity: real checkout or the compatible subset in tests/unity ------------
ifdef UNITY_DIR
  # -isystem: a third-party Unity's own headers and macros are not ours to
  # hold to -Werror; our test code still is
  UNITY_SRC := $(UNITY_DIR)/src/unity.c
  UNITY_INC := -isystem $(UNITY_DIR)/src
  UNITY_CFLAGS := $(CSTD) -O1 -g
else
  UNITY_SRC := tests/unity/unity.c
  UNITY_INC := -Itests/unity
  UNITY_CFLAGS := $(CSTD) $(WARN) -O1 -g
endif
# unity_config.h (UNITY_INCLUDE_DOUBLE etc.) reaches unity.c and every test.
UNITY_DEFS := -DUNITY_INCLUDE_CONFIG_H -Itests

TEST_SRC   := $(sort $(wildcard tests/test_*.c))
TEST_NAMES := $(notdir $(basename $(TEST_SRC)))
# Extra sources some tests need (fakes); everything else comes from the libraries.
TEST_EXTRA_test_app := tests/fakes/fake_hal.c tests/support/expect_assert.c
# the drive's tests by topic (states in test_drive.c, params, frames, limits),
# each also in the robust mode (test_drive*_robust.c), on one fixture
DRIVE_TEST_EXTRA := tests/fakes/fake_hal.c tests/support/drive_check.c tests/support/expect_assert.c \
                    tests/support/drive_fixture.c
TEST_EXTRA_test_drive := $(DRIVE_TEST_EXTRA)
TEST_EXTRA_test_drive_robust := $(DRIVE_TEST_EXTRA)
TEST_EXTRA_test_drive_params := $(DRIVE_TEST_EXTRA)
TEST_EXTRA_test_drive_params_robust := $(DRIVE_TEST_EXTRA)
TEST_EXTRA_test_drive_frames := $(DRIVE_TEST_EXTRA)
TEST_EXTRA_test_drive_frames_robust := $(DRIVE_TEST_EXTRA)
TEST_EXTRA_test_drive_limits := $(DRIVE_TEST_EXTRA)
TEST_EXTRA_test_drive_limits_robust := $(DRIVE_TEST_EXTRA)
TEST_EXTRA_test_drive_motion := tests/fakes/fake_hal.c tests/support/drive_check.c tests/support/axis_sim.c
TEST_EXTRA_test_txq := tests/fakes/fake_hal.c tests/support/expect_assert.c
TEST_EXTRA_test_param_table := tests/fakes/fake_hal.c tests/support/expect_assert.c
TEST_EXTRA_test_protocol := tests/fakes/fake_hal.c tests/support/expect_assert.c
TEST_EXTRA_test_node := tests/fakes/fake_hal.c tests/support/drive_check.c tests/support/expect_assert.c
# the closed-loop files' shared run (tests/support/closed_loop_run.h)
TEST_EXTRA_test_closed_loop := tests/support/closed_loop_run.c
TEST_EXTRA_test_closed_loop_robust := tests/support/closed_loop_run.c
TEST_EXTRA_test_closed_loop_pi := tests/support/closed_loop_run.c
# death tests of EPAC_ASSERT (tests/support/expect_assert.h)
TEST_EXTRA_test_adapt := tests/support/expect_assert.c
TEST_EXTRA_test_compensator := tests/support/expect_assert.c
TEST_EXTRA_test_controller := tests/support/expect_assert.c
TEST_EXTRA_test_friction := tests/support/expect_assert.c
TEST_EXTRA_test_observer := tests/support/expect_assert.c
TEST_EXTRA_test_params := tests/support/expect_assert.c
TEST_EXTRA_test_robust := tests/support/expect_assert.c
TEST_EXTRA_test_pi := tests/support/expect_assert.c
TEST_EXTRA_test_pstore := tests/support/expect_assert.c
TEST_EXTRA_test_param_record := tests/support/expect_assert.c
TEST_EXTRA_test_param_stage := tests/support/expect_assert.c
# The STM32F405 port: its host-testable logic, the image, the PIL and the bench.
include hal/stm32f405/f405.mk

# ---- the generated codec --------------------------------------------------------
CANTOOLS_GEN := generate_c_source --use-float --use-round --database-name epac_can
$(CODEC_SRC) $(CODEC_HDR) &: firmware/protocol/epac.dbc | $(VENV)/.installed
	@mkdir -p $(GEN_DIR)
	$(VENV)/bin/python -m cantools $(CANTOOLS_GEN) -o $(GEN_DIR) $< > /dev/null
$(LIMITS_HDR): firmware/protocol/epac.dbc tools/dbc-limits | $(VENV)/.installed
	@mkdir -p $(GEN_DIR)
	$(VENV)/bin/python tools/dbc-limits $< $@
codec: $(CODEC_SRC) $(LIMITS_HDR)

# ---- object rules, one tree per flavour ------------------------------------
# The host objects are rebuilt when HOST_CFLAGS change (the file holds them).
HOST_FLAGS_STAMP := $(BUILD)/host/cflags.txt
$(HOST_FLAGS_STAMP): FORCE
	@mkdir -p $(dir $@)
	@echo '$(HOST_CFLAGS)' | cmp -s - $@ || echo '$(HOST_CFLAGS)' > $@
FORCE:

$(BUILD)/host/%.o: %.c $(HOST_FLAGS_STAMP) | $(CODEC_HDR) $(LIMITS_HDR)
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) $(INC_SIL) -MMD -MP -c $< -o $@

# the core, on every build, without -Ihal
$(BUILD)/host/firmware/%.o: firmware/%.c $(HOST_FLAGS_STAMP) | $(CODEC_HDR) $(LIMITS_HDR)
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) $(INC_FW) -MMD -MP -c $< -o $@
$(BUILD)/asan/firmware/%.o: firmware/%.c | $(CODEC_HDR) $(LIMITS_HDR)
	@mkdir -p $(dir $@)
	$(CC) $(ASAN_CFLAGS) $(INC_FW) -MMD -MP -c $< -o $@

$(BUILD)/asan/%.o: %.c | $(CODEC_HDR) $(LIMITS_HDR)
	@mkdir -p $(dir $@)
	$(CC) $(ASAN_CFLAGS) $(INC_SIL) -MMD -MP -c $< -o $@

$(BUILD)/arm/%.o: %.c | $(CODEC_HDR) $(LIMITS_HDR)
	@mkdir -p $(dir $@)
	$(ARM_CC) $(ARM_CFLAGS) $(INC_FW) -MMD -MP -c $< -o $@

# test objects see Unity's headers and the test config
$(BUILD)/host/tests/%.o: tests/%.c $(HOST_FLAGS_STAMP) | $(CODEC_HDR) $(LIMITS_HDR)
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) $(INC_SIL) -Itests/fakes -Itests/support $(UNITY_INC) $(UNITY_DEFS) -MMD -MP -c $< -o $@
$(BUILD)/asan/tests/%.o: tests/%.c | $(CODEC_HDR) $(LIMITS_HDR)
	@mkdir -p $(dir $@)
	$(CC) $(ASAN_CFLAGS) $(INC_SIL) -Itests/fakes -Itests/support $(UNITY_INC) $(UNITY_DEFS) -MMD -MP -c $< -o $@
$(BUILD)/host/unity.o: $(UNITY_SRC) tests/unity_config.h
	@mkdir -p $(dir $@)
	$(CC) $(UNITY_CFLAGS) $(UNITY_INC) $(UNITY_DEFS) -MMD -MP -c $< -o $@
$(BUILD)/asan/unity.o: $(UNITY_SRC) tests/unity_config.h
	@mkdir -p $(dir $@)
	$(CC) $(UNITY_CFLAGS) -fsanitize=address,undefined $(UNITY_INC) $(UNITY_DEFS) -MMD -MP -c $< -o $@

# ---- libraries ----------------------------------------------------------------
define libs
$(BUILD)/$(1)/libepac.a: $(FW_SRC:%.c=$(BUILD)/$(1)/%.o)
	@rm -f $$@; $(if $(filter arm,$(1)),$(ARM_AR),$(AR)) rcs $$@ $$^
endef
$(eval $(call libs,host))
$(eval $(call libs,asan))
$(eval $(call libs,arm))

$(BUILD)/host/libsil.a: $(SIL_SRC:%.c=$(BUILD)/host/%.o)
	@rm -f $@; $(AR) rcs $@ $^
$(BUILD)/asan/libsil.a: $(SIL_SRC:%.c=$(BUILD)/asan/%.o)
	@rm -f $@; $(AR) rcs $@ $^

# The SIL as a shared library for the Python binding (epac_tools.sil): the same
# objects as epac-sil's libraries (sil/sil_lib.c is the entry point).
$(BUILD)/host/libepacsil.so: $(SIL_SRC:%.c=$(BUILD)/host/%.o) $(FW_SRC:%.c=$(BUILD)/host/%.o)
	$(CC) -shared -Wl,--no-undefined $^ -lm -o $@

# ---- programs -------------------------------------------------------------------
# libsil and libepac refer to each other (the SIL port implements the HAL the
# firmware calls), hence the link group.
LINK_LIBS = -Wl,--start-group $(filter %.a,$^) -Wl,--end-group -lm
# epac-sil is linked statically where the C library has a static form (glibc's
# libc.a and libm.a: Debian's libc6-dev): the process starts about 0.3 ms
# sooner, 2 % of the paper's 10 s run (docs/sil-profile.md), and computes the
# same bits (the same libm code, picked by the same CPU check).  Without one,
# or with SIL_STATIC=0, it is linked as the other programs are.
SIL_STATIC ?= 1
SIL_STATIC_STAMP := $(BUILD)/host/sil-static.txt
$(SIL_STATIC_STAMP): FORCE
	@mkdir -p $(dir $@)
	@echo '$(SIL_STATIC)' | cmp -s - $@ || echo '$(SIL_STATIC)' > $@
$(BUILD)/bin/epac-sil: $(BUILD)/host/sil/sil_main.o $(BUILD)/host/libsil.a $(BUILD)/host/libepac.a \
                       $(SIL_STATIC_STAMP)
	@mkdir -p $(dir $@)
	@link='$(CC) $(filter %.o,$^) $(LINK_LIBS) -o $@'; \
	 if [ '$(SIL_STATIC)' = 1 ]; then \
	   if $$link -static 2> $@.err; then echo "$$link -static"; cat $@.err >&2; rm -f $@.err; exit 0; fi; \
	   echo "note: no static link ($$(head -n 1 $@.err)); epac-sil linked dynamically"; rm -f $@.err; \
	 fi; \
	 echo "$$link"; $$link
$(BUILD)/bin/epac-bench: $(BUILD)/host/sil/sil_bench.o $(BUILD)/host/libsil.a $(BUILD)/host/libepac.a
	@mkdir -p $(dir $@)
	$(CC) $(filter %.o,$^) $(LINK_LIBS) -o $@
$(BUILD)/bin/epac-mc: $(BUILD)/host/sil/sil_mc_main.o $(BUILD)/host/libsil.a $(BUILD)/host/libepac.a
	@mkdir -p $(dir $@)
	$(CC) $(filter %.o,$^) $(LINK_LIBS) -o $@
# The template port must compile (it is the starting point of a new port).
$(BUILD)/host/hal/template/epac_port_template.o: hal/template/epac_port_template.c
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) $(INC_FW) -c $< -o $@

# ---- tests --------------------------------------------------------------------
define test_bin
$(BUILD)/$(1)/bin/$(2): $(BUILD)/$(1)/tests/$(2).o $(TEST_EXTRA_$(2):%.c=$(BUILD)/$(1)/%.o) \
                        $(BUILD)/$(1)/unity.o $(BUILD)/$(1)/libsil.a $(BUILD)/$(1)/libepac.a
	@mkdir -p $$(dir $$@)
	$(CC) $$(filter %.o,$$^) $$(LINK_LIBS) $(if $(filter asan,$(1)),$(ASAN_LDFLAGS)) -o $$@
endef
$(foreach t,$(TEST_NAMES) unity_selftest,$(eval $(call test_bin,host,$(t))))
$(foreach t,$(TEST_NAMES),$(eval $(call test_bin,asan,$(t))))

$(BUILD)/host/tests/unity_selftest.o: tests/unity_selftest/unity_selftest.c
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) $(UNITY_INC) $(UNITY_DEFS) -MMD -MP -c $< -o $@

HOST_TESTS := $(TEST_NAMES:%=$(BUILD)/host/bin/%)
ASAN_TESTS := $(TEST_NAMES:%=$(BUILD)/asan/bin/%)

.PHONY: FORCE codec all firmware arm size sil test test-c test-asan test-selftest test-arm test-rules \
        test-py bench mc compare venv clean help fuzz fuzz-ci

all: firmware $(BUILD)/bin/epac-sil $(BUILD)/bin/epac-mc $(BUILD)/host/libepacsil.so

firmware: $(BUILD)/host/libepac.a $(BUILD)/host/hal/template/epac_port_template.o
	@if command -v $(ARM_CC) >/dev/null 2>&1; then $(MAKE) --no-print-directory arm; \
	 else echo "note: $(ARM_CC) not found; Cortex-M4F build skipped (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)"; fi

arm: $(BUILD)/arm/libepac.a

size: $(BUILD)/arm/libepac.a $(F405_OUT)/epac.elf
	@tools/fw-size $(ARM_SIZE) $<
	@tools/image-check $(F405_OUT)/epac.elf --su $(call f405_su,epac) --owned $(F405_OWNED) --size-only

sil: $(BUILD)/bin/epac-sil
	@sil/run-paper.sh $(BUILD)/bin/epac-sil $(BUILD)/out

test: test-selftest test-rules test-c test-asan test-arm fuzz-ci test-py
	@if command -v $(ARM_CC) >/dev/null 2>&1; then $(MAKE) --no-print-directory test-stm32; \
	 else echo "SKIP test-stm32: $(ARM_CC) not installed"; fi

test-c: $(HOST_TESTS) $(BUILD)/bin/epac-sil
	@tests/run-c-tests.sh host $(HOST_TESTS)

test-asan: $(ASAN_TESTS)
	@ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
	  tests/run-c-tests.sh asan $(ASAN_TESTS)

test-rules:
	@tests/check-firmware-rules.sh

test-selftest: $(BUILD)/host/bin/unity_selftest
	@tests/unity_selftest/check.sh $<
	@tests/unity_selftest/check-subset.sh

test-arm:
	@if command -v $(ARM_CC) >/dev/null 2>&1; then \
	   $(MAKE) --no-print-directory arm size; \
	 else echo "SKIP test-arm: $(ARM_CC) not installed"; fi

VENV_STAMP := $(VENV)/.installed
$(VENV_STAMP): requirements.txt tools/pyproject.toml
	@test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install -q --disable-pip-version-check -r requirements.txt
	$(VENV)/bin/python -m pip install -q --disable-pip-version-check --no-deps -e tools
	@touch $@
venv: $(VENV_STAMP)

test-py: $(VENV_STAMP) $(BUILD)/bin/epac-sil $(BUILD)/bin/epac-mc $(BUILD)/host/libsil.a \
         $(BUILD)/host/libepac.a $(BUILD)/host/libepacsil.so
	$(VENV)/bin/python -m pytest -q -rs tests/python

# ---- fuzzing (clang's libFuzzer, with ASan + UBSan) ------------------------------
# make fuzz-ci: every target for a bounded number of runs (part of make test);
# make fuzz: every target for FUZZ_SECONDS each (default 600), printing
# executions, exec/s and coverage.  Corpora: tests/fuzz/corpus/<target>/ (the
# committed seeds; new finds go to build/fuzz/corpus/<target>/).
FUZZ_CC ?= $(shell command -v clang-14 || command -v clang)
FUZZ_CFLAGS := -std=c11 -g -O2 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
               $(INC_SIL) -Itests/fakes -Itests/support
FUZZ_TARGETS := fuzz_drive fuzz_scenario fuzz_socketcand
FUZZ_RUNS ?= 100000
FUZZ_SECONDS ?= 600
$(BUILD)/fuzz/fuzz_drive: tests/fuzz/fuzz_drive.c $(FW_SRC) tests/fakes/fake_hal.c \
                          tests/support/drive_check.c tests/support/axis_sim.c | $(CODEC_HDR) $(LIMITS_HDR)
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_CFLAGS) $(filter %.c,$^) -lm -o $@
$(BUILD)/fuzz/fuzz_scenario: tests/fuzz/fuzz_scenario.c sil/sil_scenario.c
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_CFLAGS) $(filter %.c,$^) -lm -o $@
$(BUILD)/fuzz/fuzz_socketcand: tests/fuzz/fuzz_socketcand.c sil/sil_socketcand_proto.c \
                               sil/sil_canlog.c sil/sil_socketcand_proto.h
	@mkdir -p $(dir $@)
	$(FUZZ_CC) $(FUZZ_CFLAGS) $(filter %.c,$^) -lm -o $@
FUZZ_BINS = $(FUZZ_TARGETS:%=$(BUILD)/fuzz/%)
fuzz-ci:
	@if [ -z "$(FUZZ_CC)" ]; then echo "SKIP fuzz-ci: clang not installed (apt-get install clang-14 libclang-rt-14-dev)"; \
	 else $(MAKE) --no-print-directory $(FUZZ_BINS) && \
	   tests/fuzz/run-fuzz.sh ci $(FUZZ_RUNS) $(BUILD)/fuzz $(FUZZ_TARGETS); fi
fuzz: $(FUZZ_BINS)
	@tests/fuzz/run-fuzz.sh long $(FUZZ_SECONDS) $(BUILD)/fuzz $(FUZZ_TARGETS)

# ---- mutation testing (long: not part of make test, not run in CI) ---------------
# make mutate-c: the firmware (firmware/src/*.c) with universalmutator, score per
# module and the survivors (tests/mutation/mutate-c --help); MUTATE_C_ARGS passes
# options or module names.  make mutate: that, then tools/epac_tools with mutmut
# (tests/mutation/mutate-py) when present.
.PHONY: mutate mutate-c
mutate-c: $(VENV_STAMP)
	@$(VENV)/bin/python tests/mutation/mutate-c $(MUTATE_C_ARGS)
mutate: $(VENV_STAMP)
	@rc=0; $(VENV)/bin/python tests/mutation/mutate-c $(MUTATE_C_ARGS) || rc=$$?; \
	 if [ -x tests/mutation/mutate-py ]; then tests/mutation/mutate-py || rc=$$?; \
	 else echo "SKIP mutate-py: tests/mutation/mutate-py not present"; fi; exit $$rc

# make bench: figures only, never a verdict (the machine is shared): the SIL's
# speed and ns per step, the SIL as a whole process (tools/bench-sil-process,
# docs/sil-profile.md), then the log tools' speed (tools/bench-log, a 300 000
# frame log) and campaign throughput (tools/bench-campaign); BENCH_SIL_ARGS,
# BENCH_LOG_ARGS and BENCH_CAMPAIGN_ARGS pass options.  make bench-mcu counts
# instructions in QEMU.
BENCH_SIL_ARGS ?=
BENCH_LOG_ARGS ?= --frames 300000
BENCH_CAMPAIGN_ARGS ?=
bench: $(BUILD)/bin/epac-bench $(BUILD)/bin/epac-sil $(BUILD)/host/libepacsil.so $(VENV_STAMP)
	@$(BUILD)/bin/epac-bench
	@echo; $(VENV)/bin/python tools/bench-sil-process $(BENCH_SIL_ARGS)
	@echo; $(VENV)/bin/python tools/bench-log $(BENCH_LOG_ARGS)
	@echo; $(VENV)/bin/python tools/bench-campaign $(BENCH_CAMPAIGN_ARGS)

# The Monte Carlo of the robust mode against the paper's (docs/robust-mode.md, "The robust
# mode"): 1000 plants, both modes, table and CDF figure in build/mc/.
mc: $(BUILD)/bin/epac-mc $(VENV_STAMP)
	@tools/mc-robust --out $(BUILD)/mc

# Every control mode side by side (tools/epac_tools/compare.py, README of the
# tools, "epac-compare"): the comparison's rows, best PI by a k_i sweep, the Monte
# Carlo; COMPARE_ARGS passes options (e.g. --quick, --markdown, --json FILE).
COMPARE_ARGS ?=
compare: $(BUILD)/bin/epac-sil $(BUILD)/bin/epac-mc $(VENV_STAMP)
	@$(VENV)/bin/epac-compare --jobs 2 $(COMPARE_ARGS)

clean:
	rm -rf $(BUILD)

help:
	@sed -n '2,18p' Makefile

-include $(shell find $(BUILD) -name '*.d' 2>/dev/null)
