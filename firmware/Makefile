# The SCARA controller firmware: the AVR build, the host-built core with its tests, and the simavr harness.
#   make            ATmega2560 ELF + HEX in build/, and its flash and RAM use (avr-size)
#   make test       the portable core built with the host compiler, and its tests ("N passed, N failed")
#   make sim        the simavr harness build/scara_firmware_sim (runs build/scara_firmware.elf on a pty)
#   make flash PORT=/dev/ttyACM0   upload with avrdude (the Mega's stk500v2 bootloader)
# Toolchain: Debian gcc-avr, avr-libc, simavr, libsimavr-dev, libelf-dev.
BUILD ?= build
MCU = atmega2560
F_CPU = 16000000UL
CORE = core/scara_protocol.c core/scara_core.c
INCLUDES = -Iinclude -Icore
WARNINGS = -Wall -Wextra -Werror -Wno-missing-field-initializers

AVR_CC = avr-gcc
AVR_CFLAGS = -mmcu=$(MCU) -DF_CPU=$(F_CPU) -Os -std=gnu11 -ffunction-sections -fdata-sections $(WARNINGS) \
             $(INCLUDES) -Iboard -include board/avr_critical.h
HOST_CFLAGS = -O2 -g -std=c11 $(WARNINGS) $(INCLUDES) -fsanitize=address,undefined
SIM_CFLAGS = -O2 -g -std=gnu11 -Wall -Wextra -Iinclude -I/usr/include/simavr -I/usr/include/simavr/parts
SIM_LIBS = -lsimavrparts -lsimavr -lelf -lpthread -lutil -lm

.PHONY: all test sim flash clean
all: $(BUILD)/scara_firmware.hex
	avr-size --format=avr --mcu=$(MCU) $(BUILD)/scara_firmware.elf

$(BUILD)/scara_firmware.elf: $(CORE) board/avr_main.c board/avr_critical.h include/scara_config.h core/*.h | $(BUILD)
	$(AVR_CC) $(AVR_CFLAGS) -Wl,--gc-sections -o $@ $(CORE) board/avr_main.c

$(BUILD)/scara_firmware.hex: $(BUILD)/scara_firmware.elf
	avr-objcopy -O ihex -R .eeprom $< $@

$(BUILD)/test_core: $(CORE) test/test_core.c include/scara_config.h core/*.h | $(BUILD)
	$(CC) $(HOST_CFLAGS) -o $@ $(CORE) test/test_core.c -lm

test: $(BUILD)/test_core
	$(BUILD)/test_core

$(BUILD)/scara_firmware_sim: sim/scara_sim.c include/scara_config.h | $(BUILD)
	$(CC) $(SIM_CFLAGS) -o $@ sim/scara_sim.c $(SIM_LIBS)

sim: $(BUILD)/scara_firmware.elf $(BUILD)/scara_firmware_sim

flash: $(BUILD)/scara_firmware.hex
	avrdude -p m2560 -c wiring -P $(PORT) -b 115200 -D -U flash:w:$<:i

$(BUILD):
	mkdir -p $@

clean:
	rm -rf $(BUILD)
