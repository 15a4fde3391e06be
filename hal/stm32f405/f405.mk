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
# -fstack-usage writes a .su file beside each object: tools/stack-check reads
# them with the linked image's call graph (make test-image).
F405_CFLAGS := $(ARM_CFLAGS) -fstack-usage
F405_INC := $(INC_FW) -I$(F405_SRC_DIR)
F405_LDFLAGS := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -nostartfiles \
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

# $(1) image name, $(2) sources
define f405_image
$(F405_OUT)/$(1).elf: $(2:%.c=$(F405_OUT)/obj/%.o) $(F405_SRC_DIR)/f405.ld
	$(ARM_CC) $(F405_LDFLAGS) -Wl,-Map=$(F405_OUT)/$(1).map $$(filter %.o,$$^) $(F405_LIBS) -o $$@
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
F405_OWNED := f405_drive f405_can_rx
$(F405_OUT)/layout.o: tests/qemu/layout.c $(CODEC_HDR) $(LIMITS_HDR)
	@mkdir -p $(dir $@)
	$(ARM_CC) $(F405_CFLAGS) $(F405_INC) -c $< -o $@
test-image: $(F405_IMAGE)
	@tools/image-check $(F405_OUT)/epac.elf --su-dir $(F405_OUT)/obj --owned $(F405_OWNED) \
	    --isr TIM3_IRQHandler CAN1_RX0_IRQHandler f405_fault_entry
test-qemu: $(F405_OUT)/epac.elf $(F405_OUT)/layout.o
	@python3 tests/qemu/boot_test.py $(F405_OUT)/epac.elf $(F405_OUT)/layout.o
.PHONY: test-image test-qemu

# ---- make bench-mcu: instructions per compensator step and drive tick ----
F405_BENCH_SRC := $(addprefix $(F405_SRC_DIR)/,f405_startup.c f405_semihost.c bench/f405_bench_main.c) $(FW_SRC)
$(eval $(call f405_image,epac-bench,$(F405_BENCH_SRC)))
QEMU_ARM ?= qemu-system-arm
bench-mcu: $(F405_OUT)/epac-bench.elf
	@$(QEMU_ARM) -M netduinoplus2 -nographic -monitor none -serial none -icount shift=0 \
	    -semihosting-config enable=on,target=native -kernel $<
.PHONY: bench-mcu

# ---- the PIL image: the drive on netduinoplus2, I/O over USART1 ----
F405_PIL_SRC := $(addprefix $(F405_SRC_DIR)/,$(F405_COMMON) f405_semihost.c pil/f405_pil_main.c) \
                hal/pil/epac_pil_link.c $(FW_SRC)
$(eval $(call f405_image,epac-pil,$(F405_PIL_SRC)))
pil-image: $(F405_OUT)/epac-pil.elf
.PHONY: pil-image
$(BUILD)/host/bin/pil_replay: $(BUILD)/host/tests/tools/pil_replay.o $(BUILD)/host/libepac.a
	@mkdir -p $(dir $@)
	$(CC) $^ -lm -o $@
$(BUILD)/host/tests/tools/pil_replay.o: tests/tools/pil_replay.c | $(CODEC_HDR) $(LIMITS_HDR)
	@mkdir -p $(dir $@)
	$(CC) $(HOST_CFLAGS) $(INC_FW) -MMD -MP -c $< -o $@
# the link and the MCU against the host twin; then epac-sil --pil against the host SIL
test-pil: $(F405_OUT)/epac-pil.elf $(BUILD)/host/bin/pil_replay $(BUILD)/bin/epac-sil $(VENV_STAMP)
	@cd tests/qemu && python3 pil_test.py ../../$(F405_OUT)/epac-pil.elf ../../$(BUILD)/host/bin/pil_replay
	@$(VENV)/bin/python tests/qemu/pil_vs_sil.py $(BUILD)/bin/epac-sil
.PHONY: test-pil

# ---- make test-stm32: everything about the port that needs no hardware ----
test-image-selftest: $(F405_OUT)/obj/hal/stm32f405/f405_startup.o
	@tests/image/check.sh $(F405_OUT)/image-selftest $<
test-stm32: test-image test-image-selftest
	@if command -v $(QEMU_ARM) >/dev/null 2>&1; then \
	   $(MAKE) --no-print-directory test-qemu test-pil; \
	 else echo "SKIP test-qemu, test-pil: $(QEMU_ARM) not installed (apt-get install qemu-system-arm)"; fi
.PHONY: test-image-selftest test-stm32
