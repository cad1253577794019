/**
 * @file beamrig_e2e.h
 * @brief End-to-end protection of the beamrig frames (AUTOSAR E2E profile 2 manner).
 *
 * Hand-written companion of the generated beamrig.[ch] (see ../PROTOCOL.md, section
 * "End-to-end protection").  A protected frame has 8 bytes:
 *
 *   byte 0        CRC-8H2F (poly 0x2F, init 0xFF, final XOR 0xFF) over bytes 1..7,
 *                 then over the data ID (not sent)
 *   byte 1 [3:0]  alive counter 0..15, +1 per frame sent; in a reply to SYNC
 *                 (TIP_SENSOR, TIP_RATE, BASE_ENCODER, DRIVE_STATUS) the SYNC cycle mod 16
 *   byte 1 [7:4]  frame flags
 *
 * Data ID of frame stream `index` at counter `c`: 16 * index + c (all distinct).
 *
 * Sender:   pack with beamrig_<frame>_pack(), then beamrig_e2e_protect().
 * Receiver: beamrig_e2e_check() first, unpack only USABLE frames (OK, WRONG_SEQUENCE).
 */

#ifndef BEAMRIG_E2E_H
#define BEAMRIG_E2E_H

#ifdef __cplusplus
extern "C" {
#endif

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define BEAMRIG_PROTOCOL_VERSION 1u

/* E2E stream index of each protected frame (its data IDs are 16*index + counter). */
#define BEAMRIG_E2E_INDEX_TIP_SENSOR 1u
#define BEAMRIG_E2E_INDEX_TIP_RATE 2u
#define BEAMRIG_E2E_INDEX_BASE_ENCODER 3u
#define BEAMRIG_E2E_INDEX_FORCE_COMMAND 4u
#define BEAMRIG_E2E_INDEX_DRIVE_STATUS 5u
#define BEAMRIG_E2E_INDEX_DRIVE_CONTROL 6u

#define BEAMRIG_E2E_DATA_ID(index, counter) ((uint8_t)(((index) << 4) | ((counter) & 0x0Fu)))

/* Receiver classification; numbering shared with beamrig.protocol.e2e.FrameStatus. */
enum beamrig_frame_status {
    BEAMRIG_OK = 0,             /* counter +1 (or first frame): use it */
    BEAMRIG_REPEATED = 1,       /* same counter again: stale, discard */
    BEAMRIG_WRONG_SEQUENCE = 2, /* counter jumped: frames lost, values current: use it */
    BEAMRIG_WRONG_CRC = 3,      /* corrupted or masqueraded: discard */
    BEAMRIG_WRONG_DLC = 4,      /* not 8 bytes: discard */
    BEAMRIG_UNKNOWN_ID = 5,     /* not ours: discard */
    BEAMRIG_OUT_OF_RANGE = 6    /* authentic, but a value is outside its range */
};

struct beamrig_e2e_sender {
    uint8_t index;   /* BEAMRIG_E2E_INDEX_* */
    uint8_t counter; /* counter of the next frame */
};

struct beamrig_e2e_receiver {
    uint8_t index;        /* BEAMRIG_E2E_INDEX_* */
    bool synced;          /* false until the first valid frame */
    uint8_t last_counter; /* counter of the last accepted frame */
    uint32_t lost;        /* frames missed, summed over all jumps */
};

/* CRC-8H2F of `length` bytes, then of `data_id` (init 0xFF, final XOR 0xFF). */
uint8_t beamrig_e2e_crc(const uint8_t *body, size_t length, uint8_t data_id);

void beamrig_e2e_sender_init(struct beamrig_e2e_sender *sender, uint8_t index);
void beamrig_e2e_receiver_init(struct beamrig_e2e_receiver *receiver, uint8_t index);

/* Write the counter into byte 1 (flags kept) and the CRC into byte 0; advance the counter. */
void beamrig_e2e_protect(struct beamrig_e2e_sender *sender, uint8_t frame[8]);

/* The same for a frame answering SYNC `cycle`: its counter is cycle mod 16 (PROTOCOL.md). */
void beamrig_e2e_protect_reply(struct beamrig_e2e_sender *sender, uint8_t frame[8], uint32_t cycle);

/* Classify one received frame of `length` bytes and advance the receiver state. */
enum beamrig_frame_status beamrig_e2e_check(struct beamrig_e2e_receiver *receiver,
                                            const uint8_t *frame, size_t length);

#ifdef __cplusplus
}
#endif

#endif
