# Offline build of the diffbot Arduino Mega 2560 firmware with Debian's gcc-avr, avr-libc and
# arduino-core-avr (no Arduino IDE, no ros_lib), and of the simavr harness that runs it on a pty.
#
#   make -C firmware            -> build/diffbot_firmware.elf, .hex (flash with avrdude, see docs/hardware.md)
#   make -C firmware sim        -> build/simavr_uart_pty (firmware in the loop)
#   make -C firmware clean
ARDUINO_AVR ?= /usr/share/arduino/hardware/arduino/avr
CORE := $(ARDUINO_AVR)/cores/arduino
VARIANT := $(ARDUINO_AVR)/variants/mega
BUILD ?= build
SKETCH := diffbot_firmware

MCU := atmega2560
DEFS := -mmcu=$(MCU) -DF_CPU=16000000L -DARDUINO=10819 -DARDUINO_AVR_MEGA2560 -DARDUINO_ARCH_AVR \
        -I$(CORE) -I$(VARIANT) -I$(SKETCH)
# gcc-avr 5.4's <float.h> defines DECIMAL_DIG only for C99 C; the core's WString.cpp needs it in C++
CXXFLAGS := -DDECIMAL_DIG=__DECIMAL_DIG__ -c -g -Os -Wall -std=gnu++11 -fpermissive -fno-exceptions \
            -ffunction-sections -fdata-sections -fno-threadsafe-statics -flto
CORE_CXXFLAGS := $(CXXFLAGS) -w
CFLAGS := -c -g -Os -w -std=gnu11 -ffunction-sections -fdata-sections -flto -fno-fat-lto-objects
LDFLAGS := -Os -g -flto -fuse-linker-plugin -Wl,--gc-sections -mmcu=$(MCU)

CORE_C := $(wildcard $(CORE)/*.c)
CORE_CPP := $(wildcard $(CORE)/*.cpp)
CORE_S := $(wildcard $(CORE)/*.S)
CORE_OBJS := $(patsubst $(CORE)/%,$(BUILD)/core/%.o,$(CORE_C) $(CORE_CPP) $(CORE_S))
APP_OBJS := $(BUILD)/$(SKETCH).ino.o $(BUILD)/rosserial_client.o

all: $(BUILD)/$(SKETCH).hex

$(BUILD)/core/%.c.o: $(CORE)/%.c
	@mkdir -p $(dir $@)
	avr-gcc $(CFLAGS) $(DEFS) $< -o $@
$(BUILD)/core/%.cpp.o: $(CORE)/%.cpp
	@mkdir -p $(dir $@)
	avr-g++ $(CORE_CXXFLAGS) $(DEFS) $< -o $@
$(BUILD)/core/%.S.o: $(CORE)/%.S
	@mkdir -p $(dir $@)
	avr-gcc -c -g -x assembler-with-cpp -flto $(DEFS) $< -o $@
$(BUILD)/core.a: $(CORE_OBJS)
	avr-gcc-ar rcs $@ $^

# the .ino becomes C++ with Arduino.h in front (the sketch declares what it uses before use)
$(BUILD)/$(SKETCH).ino.cpp: $(SKETCH)/$(SKETCH).ino
	@mkdir -p $(BUILD)
	printf '#include <Arduino.h>\n#line 1 "%s"\n' $< > $@
	cat $< >> $@
$(BUILD)/$(SKETCH).ino.o: $(BUILD)/$(SKETCH).ino.cpp $(wildcard $(SKETCH)/*.h)
	avr-g++ $(CXXFLAGS) $(DEFS) $< -o $@
$(BUILD)/rosserial_client.o: $(SKETCH)/rosserial_client.cpp $(wildcard $(SKETCH)/*.h)
	avr-g++ $(CXXFLAGS) $(DEFS) $< -o $@

$(BUILD)/$(SKETCH).elf: $(APP_OBJS) $(BUILD)/core.a
	avr-gcc $(LDFLAGS) -o $@ $(APP_OBJS) $(BUILD)/core.a -lm
	avr-size -C --mcu=$(MCU) $@
$(BUILD)/$(SKETCH).hex: $(BUILD)/$(SKETCH).elf
	avr-objcopy -O ihex -R .eeprom $< $@

# firmware in the loop: our simavr harness (UART0 on a pty)
sim: $(BUILD)/simavr_uart_pty
$(BUILD)/simavr_uart_pty: simavr/simavr_uart_pty.c
	@mkdir -p $(BUILD)
	gcc -O2 -Wall -I/usr/include/simavr -I/usr/include/simavr/avr -I/usr/include/simavr/parts \
	    $< -o $@ -lsimavr -lsimavrparts -lpthread -lutil

clean:
	rm -rf $(BUILD)

.PHONY: all sim clean
