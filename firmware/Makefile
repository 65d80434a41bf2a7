# The reference firmware's portable core (core/), and its host builds (host/):
#   make host    build/libtrms_fw.so, the core as a shared library (trms_bridge.firmware loads it)
#   make fuzz    build/fuzz_decoder, the decoder under AddressSanitizer and UBSan
# OUT chooses the output folder (default build/, next to this file).
CC ?= cc
OUT ?= build
WARN = -std=c99 -Wall -Wextra -Wpedantic -Wconversion -Werror
CORE = core/trms_protocol.c core/trms_device.c
HEADERS = core/trms_protocol.h core/trms_device.h

host: $(OUT)/libtrms_fw.so
fuzz: $(OUT)/fuzz_decoder

$(OUT)/libtrms_fw.so: $(CORE) $(HEADERS)
	mkdir -p $(OUT)
	$(CC) $(WARN) -O2 -fPIC -shared -o $@ $(CORE)

$(OUT)/fuzz_decoder: host/fuzz_decoder.c $(CORE) $(HEADERS)
	mkdir -p $(OUT)
	$(CC) $(WARN) -g -O1 -fsanitize=address,undefined -fno-sanitize-recover=all \
		-Icore -o $@ host/fuzz_decoder.c $(CORE)

.PHONY: host fuzz
