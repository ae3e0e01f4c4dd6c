# The firmware builds (firmware/README.md). From the top level: `make firmware`; here:
# `make PY=../.venv/bin/python`. The only toolchain is the ziglang package's clang
# (`python -m ziglang cc`); a system gcc or clang is used for AddressSanitizer only.
#
#   host     build/host/libgyrobot.so (core + protocol + board/host), the C vector test and
#            the fuzz harnesses
#   lpc2294  build/lpc2294/gyrobot.elf, gyrobot.hex and the size report (skipped, with a
#            message, while board/lpc2294/link.ld does not exist)
#
# Sources are globbed: a new .c under core/, protocol/ or a board builds without edits here.

PY ?= python3
ZIGCC := $(PY) -m ziglang cc
BUILD := build
HOST := $(BUILD)/host
ARM := $(BUILD)/lpc2294

# C99 and warnings as errors on both targets. -Wconversion is left out: on uint8_t/int16_t
# arithmetic (promoted to int) it flags every compound assignment. -Wmissing-prototypes is
# left out for the boards' symbols that only the emulator looks up (core/ and protocol/ are
# clean with it).
WARN := -std=c99 -pedantic -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -Wcast-qual \
        -Wundef -Wvla -Wdouble-promotion
INC := -Iinclude -Iprotocol -Icore -I.

CORE_SRC := $(wildcard core/*.c)
PROTO_SRC := $(wildcard protocol/*.c protocol/generated/*.c)
HOST_SRC := $(wildcard board/host/*.c)
ARM_SRC := $(wildcard board/lpc2294/*.c board/lpc2294/*.S)
# Headers and this file: a change of either rebuilds everything (the build is small).
HDRS := $(wildcard include/*.h core/*.h protocol/*.h protocol/generated/*.h board/*/*.h) Makefile

# ---- host ------------------------------------------------------------------------------------

HOST_CFLAGS := $(WARN) $(INC) -O2 -g -fPIC -fno-strict-aliasing
LIB_OBJ := $(patsubst %.c,$(HOST)/obj/%.o,$(CORE_SRC) $(PROTO_SRC) $(HOST_SRC))
PROTO_OBJ := $(patsubst %.c,$(HOST)/obj/%.o,$(PROTO_SRC))

.PHONY: all host lpc2294 size fuzz-harnesses fuzz-asan clean
all: host lpc2294

host: $(HOST)/libgyrobot.so $(HOST)/vector_test $(if $(wildcard fuzz/fuzz_harness.c),fuzz-harnesses)

$(HOST)/obj/%.o: %.c $(HDRS)
	@mkdir -p $(dir $@)
	$(ZIGCC) $(HOST_CFLAGS) -c -o $@ $<

$(HOST)/libgyrobot.so: $(LIB_OBJ)
	$(ZIGCC) -shared -o $@ $^

$(HOST)/vector_test: $(HOST)/obj/tests/vector_test.o $(HOST)/obj/tests/generated/gp_vectors.o \
                     $(PROTO_OBJ)
	$(ZIGCC) -o $@ $^

# ---- fuzzing: UndefinedBehaviorSanitizer through zig's clang, AddressSanitizer through a
# system compiler (zig's cc does not link the ASan run-time) ---------------------------------

SAN_SRC := fuzz/fuzz_harness.c $(PROTO_SRC)
UBSAN := -fsanitize=undefined -fno-sanitize-recover=all
SYSCC := $(shell command -v gcc 2>/dev/null || command -v clang 2>/dev/null)

fuzz-harnesses: $(HOST)/fuzz_ubsan fuzz-asan

$(HOST)/fuzz_ubsan: $(SAN_SRC) $(HDRS)
	@mkdir -p $(dir $@)
	$(ZIGCC) $(WARN) $(INC) -O2 -g $(UBSAN) -o $@ $(SAN_SRC)

ifeq ($(SYSCC),)
fuzz-asan:
	@echo "fuzz-asan: skipped: no system gcc or clang for AddressSanitizer (ziglang's cc does not link it)"
else
fuzz-asan: $(HOST)/fuzz_asan
$(HOST)/fuzz_asan: $(SAN_SRC) $(HDRS)
	@mkdir -p $(dir $@)
	$(SYSCC) $(WARN) $(INC) -O2 -g -fno-omit-frame-pointer -fsanitize=address $(UBSAN) \
	    -o $@ $(SAN_SRC)
endif

# ---- LPC2294 ---------------------------------------------------------------------------------

LDSCRIPT := board/lpc2294/link.ld
# ARM7TDMI-S: no FPU (soft-float ABI; the size report fails on any float helper linked in), no
# divide instruction (compiler_rt's __aeabi_uidiv and friends, so no -nostdlib). No unwind
# tables: C needs none, and they cost flash. Unused functions and data are dropped at link time.
ARM_CFLAGS := -target arm-freestanding-eabi -mcpu=arm7tdmi -mfloat-abi=soft -ffreestanding \
              $(WARN) $(INC) -Os -g -ffunction-sections -fdata-sections -fno-strict-aliasing \
              -fno-unwind-tables -fno-asynchronous-unwind-tables
ARM_OBJ := $(patsubst %,$(ARM)/obj/%.o,$(CORE_SRC) $(PROTO_SRC) $(ARM_SRC))

ifeq ($(wildcard $(LDSCRIPT)),)
lpc2294:
	@echo "lpc2294: skipped: $(LDSCRIPT) does not exist yet (board/lpc2294 brings it)"
size:
	@echo "size: skipped: no LPC2294 image ($(LDSCRIPT) does not exist yet)"
else
lpc2294: $(ARM)/gyrobot.elf $(ARM)/gyrobot.hex size

$(ARM)/obj/%.c.o: %.c $(HDRS)
	@mkdir -p $(dir $@)
	$(ZIGCC) $(ARM_CFLAGS) -c -o $@ $<

$(ARM)/obj/%.S.o: %.S $(HDRS)
	@mkdir -p $(dir $@)
	$(ZIGCC) $(ARM_CFLAGS) -c -o $@ $<

$(ARM)/gyrobot.elf: $(ARM_OBJ) $(LDSCRIPT)
	$(ZIGCC) $(ARM_CFLAGS) -T $(LDSCRIPT) -Wl,--gc-sections -o $@ $(ARM_OBJ)

$(ARM)/gyrobot.hex: $(ARM)/gyrobot.elf tools/image.py
	$(PY) tools/image.py ihex $< $@

# Always printed; fails when the image does not fit the chip.
size: $(ARM)/gyrobot.elf
	$(PY) tools/image.py size $<
endif

clean:
	rm -rf $(BUILD)
