# hal/stm32f405/f405.mk - the STM32F405 board port (included by the Makefile).
#
# Host unit tests of the port's pure logic link its sources directly.
TEST_EXTRA_test_f405_encoder := hal/stm32f405/f405_encoder.c
TEST_EXTRA_test_f405_dac := hal/stm32f405/f405_dac.c
TEST_EXTRA_test_f405_can := hal/stm32f405/f405_can_util.c
# (test_pil_link: the link is part of libsil, the PIL host side)

# ---- the board image: make image -> build/stm32f405/epac.{elf,hex,bin,map} ----
ARM_OBJCOPY ?= arm-none-eabi-objcopy
F405_SRC_DIR := hal/stm32f405
F405_OUT := $(BUILD)/stm32f405
# Link-time optimisation: the firmware stays modular in its sources (one
# module per file), and the image's compiler inlines across them (the
# compensator's parts into its step, the codec and the queue into the
# protocol): fewer instructions per tick and a smaller image, the same
# arithmetic (no FMA contraction in -std=c11; tests/qemu/pil_vs_sil.py holds
# the MCU to the host build bit for bit).  The start-up file is compiled
# without it: its naked fault entry calls by name from assembly.
# -fstack-usage writes the stack frames at link time, one file per image
# (IMAGE.elf.ltrans0.ltrans.su, -flto-partition=one), and beside the
# start-up object: tools/image-check reads both with the linked image's call
# graph (make test-image).
F405_LTO := -flto -flto-partition=one
F405_CFLAGS := $(ARM_CFLAGS) -fstack-usage
F405_INC := $(INC_PORT) -I$(F405_SRC_DIR)
F405_LDFLAGS := $(ARM_CFLAGS) $(F405_LTO) -fstack-usage -nostartfiles \
                -T $(F405_SRC_DIR)/f405.ld -Wl,--gc-sections -Wl,--no-warn-rwx-segments
F405_LIBS := -Wl,--start-group -lc -lm -lgcc -Wl,--end-group
# the port's drivers, shared by every image
F405_COMMON := f405_startup.c f405_clock.c f405_periph.c f405_encoder.c f405_dac.c \
               f405_can_util.c
F405_BOARD_SRC := $(addprefix $(F405_SRC_DIR)/,$(F405_COMMON) f405_bxcan.c f405_flash.c \
                    f405_port.c f405_main.c) $(FW_SRC)

$(F405_OUT)/obj/%.o: %.c | $(CODEC_HDR) $(LIMITS_HDR)
	@mkdir -p $(dir $@)
	$(ARM_CC) $(F405_CFLAGS) $(F405_INC) -MMD -MP -c $< -o $@
$(F405_OUT)/lto/%.o: %.c | $(CODEC_HDR) $(LIMITS_HDR)
	@mkdir -p $(dir $@)
	$(ARM_CC) $(F405_CFLAGS) $(F405_LTO) $(F405_INC) -MMD -MP -c $< -o $@
F405_STARTUP_OBJ := $(F405_OUT)/obj/$(F405_SRC_DIR)/f405_startup.o
# the objects of an image's sources: the start-up plain, the rest LTO
# ($(2) = plain: every object plain, linked without LTO)
f405_objs = $(foreach f,$(1),$(if $(or $(filter %/f405_startup.c,$(f)),$(filter sil/%,$(f)),$(2)),$(F405_OUT)/obj/$(f:%.c=%.o),$(F405_OUT)/lto/$(f:%.c=%.o)))
# the stack frames of an image (see F405_LTO)
f405_su = $(F405_STARTUP_OBJ:%.o=%.su) $(F405_OUT)/$(1).elf.ltrans0.ltrans.su

# $(1) image name, $(2) sources, $(3) "plain" for an image without LTO
define f405_image
$(F405_OUT)/$(1).elf: $(call f405_objs,$(2),$(3)) $(F405_SRC_DIR)/f405.ld
	$(ARM_CC) $(if $(3),$$(filter-out $(F405_LTO),$$(F405_LDFLAGS)),$$(F405_LDFLAGS)) -Wl,-Map=$(F405_OUT)/$(1).map $$(filter %.o,$$^) $(F405_LIBS) -o $$@
$(F405_OUT)/$(1).hex: $(F405_OUT)/$(1).elf
	$(ARM_OBJCOPY) -O ihex $$< $$@
$(F405_OUT)/$(1).bin: $(F405_OUT)/$(1).elf
	$(ARM_OBJCOPY) -O binary $$< $$@
endef
$(eval $(call f405_image,epac,$(F405_BOARD_SRC)))

F405_IMAGE := $(F405_OUT)/epac.elf $(F405_OUT)/epac.hex $(F405_OUT)/epac.bin
image: $(F405_IMAGE)
	@$(ARM_SIZE) $(F405_OUT)/epac.elf

# ---- flash it (needs an ST-LINK probe and the board; not testable here) ----
# FLASH_TOOL=openocd (default) or st-flash; Debian: apt-get install openocd / stlink-tools
FLASH_TOOL ?= openocd
flash: $(F405_IMAGE)
ifeq ($(FLASH_TOOL),st-flash)
	st-flash --reset write $(F405_OUT)/epac.bin 0x08000000
else
	openocd -f interface/stlink.cfg -f target/stm32f4x.cfg \
	        -c "program $(F405_OUT)/epac.elf verify reset exit"
endif

.PHONY: image flash

# ---- checks of the image (part of make test) ----
F405_OWNED := f405_node f405_can_rx
# the offsets the QEMU tests read the drive's RAM by: rebuilt when any
# header it includes changes (a stale layout reads the wrong bytes)
$(F405_OUT)/layout.o: tests/qemu/layout.c $(CODEC_HDR) $(LIMITS_HDR)
	@mkdir -p $(dir $@)
	$(ARM_CC) $(F405_CFLAGS) $(F405_INC) -MMD -MP -c $< -o $@
test-image: $(F405_IMAGE)
	@tools/image-check $(F405_OUT)/epac.elf --su $(call f405_su,epac) --owned $(F405_OWNED) \
	    --isr TIM3_IRQHandler CAN1_RX0_IRQHandler f405_fault_entry
test-qemu: $(F405_OUT)/epac.elf $(F405_OUT)/layout.o
	@python3 tests/qemu/boot_test.py $(F405_OUT)/epac.elf $(F405_OUT)/layout.o
.PHONY: test-image test-qemu

# ---- make bench-mcu: instructions per compensator step and drive tick ----
# Two images: the figures from one that links the firmware as the board
# does (LTO); the breakdown of a step into its parts from a second without
# LTO (BENCH_PARTS), where each part is a function of its own: inlined into
# the step, a part has no instructions of its own to count.
# The closed-loop workload runs the SIL's plant on the MCU (double
# precision in software, outside the counted calls), compiled without LTO
# so that it cannot change what the compensator's step inlines.
F405_BENCH_PLANT := $(addprefix sil/,sil_world.c sil_plant.c sil_actuator.c sil_sensor.c sil_rng.c)
F405_BENCH_SRC := $(addprefix $(F405_SRC_DIR)/,f405_startup.c f405_semihost.c bench/f405_bench_main.c) \
                  hal/null/epac_port_null.c $(F405_BENCH_PLANT) $(FW_SRC)
$(F405_OUT)/lto/$(F405_SRC_DIR)/bench/f405_bench_main.o $(F405_OUT)/obj/$(F405_SRC_DIR)/bench/f405_bench_parts.o: F405_INC += -Isil
# The plant's libm does not fit the board's 48 KiB code region: the bench
# images (never flashed) get a larger one, the board image's layout
# otherwise.
F405_BENCH_LD := $(F405_OUT)/f405-bench.ld
$(F405_BENCH_LD): $(F405_SRC_DIR)/f405.ld
	@mkdir -p $(dir $@)
	sed -e 's/LENGTH = 48K/LENGTH = 240K/' -e 's/ORIGIN = 0x0800C000/ORIGIN = 0x0803C000/' $< > $@
$(F405_OUT)/epac-bench.elf $(F405_OUT)/epac-bench-parts.elf: $(F405_BENCH_LD)
$(F405_OUT)/epac-bench.elf $(F405_OUT)/epac-bench-parts.elf: \
    F405_LDFLAGS := $(subst -T $(F405_SRC_DIR)/f405.ld,-T $(F405_BENCH_LD),$(F405_LDFLAGS))
$(eval $(call f405_image,epac-bench,$(F405_BENCH_SRC)))
F405_BENCH_PARTS_SRC := $(F405_BENCH_SRC:$(F405_SRC_DIR)/bench/f405_bench_main.c=$(F405_SRC_DIR)/bench/f405_bench_parts.c)
$(F405_OUT)/obj/$(F405_SRC_DIR)/bench/f405_bench_parts.o: $(F405_SRC_DIR)/bench/f405_bench_main.c | $(CODEC_HDR) $(LIMITS_HDR)
	@mkdir -p $(dir $@)
	$(ARM_CC) $(F405_CFLAGS) $(F405_INC) -DBENCH_PARTS -MMD -MP -c $< -o $@
$(eval $(call f405_image,epac-bench-parts,$(F405_BENCH_PARTS_SRC),plain))
QEMU_ARM ?= qemu-system-arm
F405_QEMU_BENCH = $(QEMU_ARM) -M netduinoplus2 -nographic -monitor none -serial none -icount shift=0 \
	    -semihosting-config enable=on,target=native -kernel
bench-mcu: $(F405_OUT)/epac-bench.elf $(F405_OUT)/epac-bench-parts.elf
	@$(F405_QEMU_BENCH) $(F405_OUT)/epac-bench.elf
	@$(F405_QEMU_BENCH) $(F405_OUT)/epac-bench-parts.elf
.PHONY: bench-mcu

# ---- the PIL image: the drive on netduinoplus2, I/O over USART1 ----
F405_PIL_SRC := $(addprefix $(F405_SRC_DIR)/,$(F405_COMMON) f405_semihost.c pil/f405_pil_main.c) \
                hal/pil/epac_pil_link.c $(FW_SRC)
$(eval $(call f405_image,epac-pil,$(F405_PIL_SRC)))
pil-image: $(F405_OUT)/epac-pil.elf
.PHONY: pil-image
$(BUILD)/host/bin/pil_replay: $(BUILD)/host/tests/tools/pil_replay.o \
                              $(BUILD)/host/hal/null/epac_port_null.o $(BUILD)/host/libepac.a
	@mkdir -p $(dir $@)
	$(CC) $^ -lm -o $@
$(BUILD)/host/tests/tools/pil_replay.o: tests/tools/pil_replay.c | $(CODEC_HDR) $(LIMITS_HDR)
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) $(INC_PORT) -MMD -MP -c $< -o $@
# the link and the MCU against the host twin; then epac-sil --pil against the host SIL
test-pil: $(F405_OUT)/epac-pil.elf $(BUILD)/host/bin/pil_replay $(BUILD)/bin/epac-sil $(VENV_STAMP)
	@cd tests/qemu && python3 pil_test.py ../../$(F405_OUT)/epac-pil.elf ../../$(BUILD)/host/bin/pil_replay
	@$(VENV)/bin/python tests/qemu/pil_vs_sil.py $(BUILD)/bin/epac-sil
.PHONY: test-pil

# ---- make test-stm32: everything about the port that needs no hardware ----
test-image-selftest: $(F405_STARTUP_OBJ)
	@tests/image/check.sh $(F405_OUT)/image-selftest $<
test-stm32: test-image test-image-selftest
	@if command -v $(QEMU_ARM) >/dev/null 2>&1; then \
	   $(MAKE) --no-print-directory test-qemu test-pil; \
	 else echo "SKIP test-qemu, test-pil: $(QEMU_ARM) not installed (apt-get install qemu-system-arm)"; fi
.PHONY: test-image-selftest test-stm32
