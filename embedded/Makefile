# Cross-compilation of the controller library for Cortex-M and the vector runner for QEMU's MPS2 boards
# (docs/embedded.md). Called by the top Makefile (`make embedded`); every product goes to $(OUT)/<target>/.
#   m4f : Cortex-M4F, single precision (-mfpu=fpv4-sp-d16 -mfloat-abi=hard), board mps2-an386
#   m7  : Cortex-M7, double precision (-mfpu=fpv5-d16 -mfloat-abi=hard), board mps2-an500
#   m7f : Cortex-M7, single precision, board mps2-an500
CC := arm-none-eabi-gcc
SRC := ../csrc/ctrl
OUT ?= ../build/embedded
# the controller sources of the MCU library (docs/embedded.md §1 names the ones each controller needs)
CTRL := fjc_switching fjc_pd fjc_dsmc fjc_sme fjc_diff
COMMON := -std=c99 -O2 -fno-math-errno -fno-tree-loop-distribute-patterns -ffunction-sections -fdata-sections -fstack-usage -Wall -Wextra -I$(SRC)
F32 := -DFJC_SINGLE_PRECISION -Wdouble-promotion -Wfloat-conversion -Werror
FLAGS_m4f := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard $(F32)
FLAGS_m7 := -mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard
FLAGS_m7f := -mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard $(F32)
LDFLAGS := --specs=nano.specs --specs=rdimon.specs -nostartfiles -T mps2.ld -Wl,--gc-sections -Wl,-Map=$$@.map
TARGETS := m4f m7 m7f

.PHONY: all clean
SIZES := none pd dsmc sme
all: $(foreach t,$(TARGETS),$(OUT)/$(t)/fjc_runner.elf $(foreach z,$(SIZES),$(OUT)/$(t)/size_$(z).elf))

define target
$(OUT)/$(1)/%.o: $(SRC)/%.c $(wildcard $(SRC)/*.h) | $(OUT)/$(1)
	@$(CC) $(COMMON) $(FLAGS_$(1)) -c $$< -o $$@
$(OUT)/$(1)/fjc_runner.o: fjc_runner.c fjc_systick.h $(wildcard $(SRC)/*.h) | $(OUT)/$(1)
	@$(CC) $(COMMON) $(FLAGS_$(1)) -DFJC_RUNNER_MCU -c $$< -o $$@
$(OUT)/$(1)/startup.o: startup.c | $(OUT)/$(1)
	@$(CC) $(COMMON) $(FLAGS_$(1)) -c $$< -o $$@
$(OUT)/$(1)/fjc_runner.elf: $(OUT)/$(1)/fjc_runner.o $(OUT)/$(1)/startup.o $(foreach c,$(CTRL),$(OUT)/$(1)/$(c).o) mps2.ld
	@$(CC) $(FLAGS_$(1)) $(LDFLAGS) $$(filter %.o,$$^) -lm -o $$@
	@echo "built $$@"
$(OUT)/$(1)/size_%.elf: size_main.c startup.c $(foreach c,$(CTRL),$(OUT)/$(1)/$(c).o) mps2.ld
	@$(CC) $(COMMON) $(FLAGS_$(1)) -DFJC_SIZE_ONLY -DFJC_SIZE_$$(shell echo $$* | tr a-z A-Z) -dumpdir $(OUT)/$(1)/size_$$*- \
	  --specs=nano.specs --specs=nosys.specs -nostartfiles -T mps2.ld -Wl,--gc-sections size_main.c startup.c \
	  $$(filter %.o,$$^) -lm -o $$@
$(OUT)/$(1):
	@mkdir -p $$@
endef
$(foreach t,$(TARGETS),$(eval $(call target,$(t))))

clean:
	rm -rf $(OUT)
