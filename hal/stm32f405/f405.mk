# hal/stm32f405/f405.mk - the STM32F405 board port (included by the Makefile).
#
# Host unit tests of the port's pure logic link its sources directly.
TEST_EXTRA_test_f405_encoder := hal/stm32f405/f405_encoder.c
TEST_EXTRA_test_f405_dac := hal/stm32f405/f405_dac.c
TEST_EXTRA_test_f405_can := hal/stm32f405/f405_can_util.c
