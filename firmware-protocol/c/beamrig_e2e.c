/**
 * @file beamrig_e2e.c
 * @brief End-to-end protection of the beamrig frames; see beamrig_e2e.h.
 */

#include "beamrig_e2e.h"

static uint8_t crc8h2f_update(uint8_t crc, uint8_t byte)
{
    crc ^= byte;
    for (int bit = 0; bit < 8; bit++) {
        crc = (crc & 0x80u) ? (uint8_t)((crc << 1) ^ 0x2Fu) : (uint8_t)(crc << 1);
    }
    return crc;
}

uint8_t beamrig_e2e_crc(const uint8_t *body, size_t length, uint8_t data_id)
{
    uint8_t crc = 0xFFu;
    for (size_t i = 0; i < length; i++) {
        crc = crc8h2f_update(crc, body[i]);
    }
    return (uint8_t)(crc8h2f_update(crc, data_id) ^ 0xFFu);
}

void beamrig_e2e_sender_init(struct beamrig_e2e_sender *sender, uint8_t index)
{
    sender->index = index;
    sender->counter = 0u;
}

void beamrig_e2e_receiver_init(struct beamrig_e2e_receiver *receiver, uint8_t index)
{
    receiver->index = index;
    receiver->synced = false;
    receiver->last_counter = 0u;
    receiver->lost = 0u;
}

void beamrig_e2e_protect(struct beamrig_e2e_sender *sender, uint8_t frame[8])
{
    uint8_t counter = sender->counter;
    frame[1] = (uint8_t)((frame[1] & 0xF0u) | counter);
    frame[0] = beamrig_e2e_crc(&frame[1], 7u, BEAMRIG_E2E_DATA_ID(sender->index, counter));
    sender->counter = (uint8_t)((counter + 1u) & 0x0Fu);
}

void beamrig_e2e_protect_reply(struct beamrig_e2e_sender *sender, uint8_t frame[8], uint32_t cycle)
{
    sender->counter = (uint8_t)(cycle & 0x0Fu);
    beamrig_e2e_protect(sender, frame);
}

enum beamrig_frame_status beamrig_e2e_check(struct beamrig_e2e_receiver *receiver,
                                            const uint8_t *frame, size_t length)
{
    if (length != 8u) {
        return BEAMRIG_WRONG_DLC;
    }
    uint8_t counter = frame[1] & 0x0Fu;
    if (beamrig_e2e_crc(&frame[1], 7u, BEAMRIG_E2E_DATA_ID(receiver->index, counter)) != frame[0]) {
        return BEAMRIG_WRONG_CRC;
    }
    if (!receiver->synced) {
        receiver->synced = true;
        receiver->last_counter = counter;
        return BEAMRIG_OK;
    }
    uint8_t delta = (uint8_t)((counter - receiver->last_counter) & 0x0Fu);
    if (delta == 0u) {
        return BEAMRIG_REPEATED;
    }
    receiver->last_counter = counter;
    if (delta == 1u) {
        return BEAMRIG_OK;
    }
    receiver->lost += (uint32_t)(delta - 1u);
    return BEAMRIG_WRONG_SEQUENCE;
}
