# beamrig's CiA 402 test drive: this folder's object dictionary and application, built
# against an unmodified CANopenLinux + CANopenNode tree (a copy: tools/build-canopennode-drive).
#
#   make STACK=/path/to/CANopenLinux BUILD=/path/to/build
#
# CANopenLinux's own main (CO_main_basic.c) runs the node, renamed canopend_main so that
# drive_main.c parses the drive's options first.  Build-time configuration only (no source
# of the stack changes):
#   CO_USE_APPLICATION                   the CO_application.h hooks (drive_app.c)
#   multi-threaded (no CO_SINGLE_THREAD) app_programRt runs only in CANopenLinux's RT thread
#   TMR_THREAD_INTERVAL_US=250           the RT thread's period: SYNC -> TPDO within 250 us
#   NMT_CONTROL=0                        boot into PRE-OPERATIONAL and stay there until the
#                                        master's NMT start; communication errors do not
#                                        change the NMT state (the 402 application reacts)
#   CO_CONFIG_GLOBAL_RT_FLAG_CALLBACK_PRE=CO_CONFIG_FLAG_CALLBACK_PRE
#                                        RPDO receive callback (the drive's RPDO deadline)
#   CO_CONFIG_STORAGE=0                  no parameter files: every start is a power-on
STACK ?= $(error STACK=path/to/CANopenLinux (copied by tools/build-canopennode-drive))
BUILD ?= build
PEER := $(patsubst %/,%,$(dir $(abspath $(lastword $(MAKEFILE_LIST)))))
TARGET := $(BUILD)/beamrig-cia402-drive

STACK_SOURCES := CO_driver.c CO_error.c CO_epoll_interface.c CO_storageLinux.c \
	CANopenNode/301/CO_ODinterface.c CANopenNode/301/CO_NMT_Heartbeat.c \
	CANopenNode/301/CO_HBconsumer.c CANopenNode/301/CO_Emergency.c \
	CANopenNode/301/CO_SDOserver.c CANopenNode/301/CO_SDOclient.c CANopenNode/301/CO_TIME.c \
	CANopenNode/301/CO_SYNC.c CANopenNode/301/CO_PDO.c CANopenNode/301/crc16-ccitt.c \
	CANopenNode/301/CO_fifo.c CANopenNode/303/CO_LEDs.c CANopenNode/304/CO_GFC.c \
	CANopenNode/304/CO_SRDO.c CANopenNode/305/CO_LSSslave.c CANopenNode/305/CO_LSSmaster.c \
	CANopenNode/309/CO_gateway_ascii.c CANopenNode/storage/CO_storage.c \
	CANopenNode/extra/CO_trace.c CANopenNode/CANopen.c CO_main_basic.c
PEER_SOURCES := OD.c drive_app.c drive_main.c

DEFS := -DCO_USE_APPLICATION -DTMR_THREAD_INTERVAL_US=250 -DNMT_CONTROL=0 \
	-DCO_CONFIG_GLOBAL_RT_FLAG_CALLBACK_PRE=CO_CONFIG_FLAG_CALLBACK_PRE -DCO_CONFIG_STORAGE=0
CC ?= cc
CFLAGS ?= -O2 -g -Wall
ALL_CFLAGS := $(CFLAGS) -pthread $(DEFS) -I$(PEER) -I$(STACK) -I$(STACK)/CANopenNode
HEADERS := $(wildcard $(PEER)/*.h)

STACK_OBJS := $(STACK_SOURCES:%.c=$(BUILD)/obj/stack/%.o)
PEER_OBJS := $(PEER_SOURCES:%.c=$(BUILD)/obj/peer/%.o)

.PHONY: all clean
all: $(TARGET)

$(BUILD)/obj/stack/CO_main_basic.o: $(STACK)/CO_main_basic.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) -Dmain=canopend_main -c $< -o $@

$(BUILD)/obj/stack/%.o: $(STACK)/%.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) -c $< -o $@

$(BUILD)/obj/peer/%.o: $(PEER)/%.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) -c $< -o $@

$(TARGET): $(STACK_OBJS) $(PEER_OBJS)
	$(CC) -pthread $^ -lm -o $@

clean:
	rm -rf $(BUILD)/obj $(TARGET)
