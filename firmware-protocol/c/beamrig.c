/**
 * @file beamrig.c
 *
 *
 * @copyright Copyright (c) 2018-2019 Erik Moqvist
 *
 * @par License
 * The MIT License (MIT)
 *
 * Permission is hereby granted, free of charge, to any person
 * obtaining a copy of this software and associated documentation
 * files (the "Software"), to deal in the Software without
 * restriction, including without limitation the rights to use, copy,
 * modify, merge, publish, distribute, sublicense, and/or sell copies
 * of the Software, and to permit persons to whom the Software is
 * furnished to do so, subject to the following conditions:
 *
 * The above copyright notice and this permission notice shall be
 * included in all copies or substantial portions of the Software.
 *
 * THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND,
 * EXPRESS OR IMPLIED, INCLUDING BUT NOT LIMITED TO THE WARRANTIES OF
 * MERCHANTABILITY, FITNESS FOR A PARTICULAR PURPOSE AND
 * NONINFRINGEMENT. IN NO EVENT SHALL THE AUTHORS OR COPYRIGHT HOLDERS
 * BE LIABLE FOR ANY CLAIM, DAMAGES OR OTHER LIABILITY, WHETHER IN AN
 * ACTION OF CONTRACT, TORT OR OTHERWISE, ARISING FROM, OUT OF OR IN
 * CONNECTION WITH THE SOFTWARE OR THE USE OR OTHER DEALINGS IN THE
 * SOFTWARE.
 */

#include <math.h>
#include <string.h>

#include "beamrig.h"

static inline uint8_t pack_left_shift_u8(
    uint8_t value,
    uint8_t shift,
    uint8_t mask)
{
    return (uint8_t)((uint8_t)(value << shift) & mask);
}

static inline uint8_t pack_left_shift_u16(
    uint16_t value,
    uint8_t shift,
    uint8_t mask)
{
    return (uint8_t)((uint8_t)(value << shift) & mask);
}

static inline uint8_t pack_left_shift_u32(
    uint32_t value,
    uint8_t shift,
    uint8_t mask)
{
    return (uint8_t)((uint8_t)(value << shift) & mask);
}

static inline uint8_t pack_right_shift_u16(
    uint16_t value,
    uint8_t shift,
    uint8_t mask)
{
    return (uint8_t)((uint8_t)(value >> shift) & mask);
}

static inline uint8_t pack_right_shift_u32(
    uint32_t value,
    uint8_t shift,
    uint8_t mask)
{
    return (uint8_t)((uint8_t)(value >> shift) & mask);
}

static inline uint16_t unpack_left_shift_u16(
    uint8_t value,
    uint8_t shift,
    uint8_t mask)
{
    return (uint16_t)((uint16_t)(value & mask) << shift);
}

static inline uint32_t unpack_left_shift_u32(
    uint8_t value,
    uint8_t shift,
    uint8_t mask)
{
    return (uint32_t)((uint32_t)(value & mask) << shift);
}

static inline uint8_t unpack_right_shift_u8(
    uint8_t value,
    uint8_t shift,
    uint8_t mask)
{
    return (uint8_t)((uint8_t)(value & mask) >> shift);
}

static inline uint16_t unpack_right_shift_u16(
    uint8_t value,
    uint8_t shift,
    uint8_t mask)
{
    return (uint16_t)((uint16_t)(value & mask) >> shift);
}

static inline uint32_t unpack_right_shift_u32(
    uint8_t value,
    uint8_t shift,
    uint8_t mask)
{
    return (uint32_t)((uint32_t)(value & mask) >> shift);
}

static uint64_t cantools_unsigned_from_double(double value)
{
    if (value < 0) {
        return 0;
    }

    return (uint64_t)value;
}

int beamrig_estop_pack(
    uint8_t *dst_p,
    const struct beamrig_estop_t *src_p,
    size_t size)
{
    if (size < 2u) {
        return (-EINVAL);
    }

    memset(&dst_p[0], 0, 2);

    dst_p[0] |= pack_left_shift_u8(src_p->source, 0u, 0xffu);
    dst_p[1] |= pack_left_shift_u8(src_p->reason, 0u, 0xffu);

    return (2);
}

int beamrig_estop_unpack(
    struct beamrig_estop_t *dst_p,
    const uint8_t *src_p,
    size_t size)
{
    if (size < 2u) {
        return (-EINVAL);
    }

    dst_p->source = unpack_right_shift_u8(src_p[0], 0u, 0xffu);
    dst_p->reason = unpack_right_shift_u8(src_p[1], 0u, 0xffu);

    return (0);
}

int beamrig_estop_init(struct beamrig_estop_t *msg_p)
{
    if (msg_p == NULL) return -1;

    memset(msg_p, 0, sizeof(struct beamrig_estop_t));

    return 0;
}

uint8_t beamrig_estop_source_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_estop_source_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_estop_source_is_in_range(uint8_t value)
{
    return ((value >= 1u) && (value <= 15u));
}

bool beamrig_estop_source_is_in_phys_range(double value)
{
    return ((value >= 1.0) && (value <= 15.0));
}

uint8_t beamrig_estop_reason_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_estop_reason_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_estop_reason_is_in_range(uint8_t value)
{
    return (value <= 18u);
}

bool beamrig_estop_reason_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 18.0));
}

int beamrig_sync_pack(
    uint8_t *dst_p,
    const struct beamrig_sync_t *src_p,
    size_t size)
{
    if (size < 6u) {
        return (-EINVAL);
    }

    memset(&dst_p[0], 0, 6);

    dst_p[0] |= pack_left_shift_u32(src_p->cycle, 0u, 0xffu);
    dst_p[1] |= pack_right_shift_u32(src_p->cycle, 8u, 0xffu);
    dst_p[2] |= pack_right_shift_u32(src_p->cycle, 16u, 0xffu);
    dst_p[3] |= pack_right_shift_u32(src_p->cycle, 24u, 0xffu);
    dst_p[4] |= pack_left_shift_u16(src_p->period_us, 0u, 0xffu);
    dst_p[5] |= pack_right_shift_u16(src_p->period_us, 8u, 0xffu);

    return (6);
}

int beamrig_sync_unpack(
    struct beamrig_sync_t *dst_p,
    const uint8_t *src_p,
    size_t size)
{
    if (size < 6u) {
        return (-EINVAL);
    }

    dst_p->cycle = unpack_right_shift_u32(src_p[0], 0u, 0xffu);
    dst_p->cycle |= unpack_left_shift_u32(src_p[1], 8u, 0xffu);
    dst_p->cycle |= unpack_left_shift_u32(src_p[2], 16u, 0xffu);
    dst_p->cycle |= unpack_left_shift_u32(src_p[3], 24u, 0xffu);
    dst_p->period_us = unpack_right_shift_u16(src_p[4], 0u, 0xffu);
    dst_p->period_us |= unpack_left_shift_u16(src_p[5], 8u, 0xffu);

    return (0);
}

int beamrig_sync_init(struct beamrig_sync_t *msg_p)
{
    if (msg_p == NULL) return -1;

    memset(msg_p, 0, sizeof(struct beamrig_sync_t));

    return 0;
}

uint32_t beamrig_sync_cycle_encode(double value)
{
    return (uint32_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_sync_cycle_decode(uint32_t value)
{
    return ((double)value);
}

bool beamrig_sync_cycle_is_in_range(uint32_t value)
{
    (void)value;

    return (true);
}

bool beamrig_sync_cycle_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 4294967295.0));
}

uint16_t beamrig_sync_period_us_encode(double value)
{
    return (uint16_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_sync_period_us_decode(uint16_t value)
{
    return ((double)value);
}

bool beamrig_sync_period_us_is_in_range(uint16_t value)
{
    return (value >= 1u);
}

bool beamrig_sync_period_us_is_in_phys_range(double value)
{
    return ((value >= 1.0) && (value <= 65535.0));
}

int beamrig_emcy_controller_pack(
    uint8_t *dst_p,
    const struct beamrig_emcy_controller_t *src_p,
    size_t size)
{
    if (size < 8u) {
        return (-EINVAL);
    }

    memset(&dst_p[0], 0, 8);

    dst_p[0] |= pack_left_shift_u8(src_p->fault, 0u, 0xffu);
    dst_p[1] |= pack_left_shift_u8(src_p->severity, 0u, 0xffu);
    dst_p[2] |= pack_left_shift_u16(src_p->detail, 0u, 0xffu);
    dst_p[3] |= pack_right_shift_u16(src_p->detail, 8u, 0xffu);
    dst_p[4] |= pack_left_shift_u32(src_p->cycle, 0u, 0xffu);
    dst_p[5] |= pack_right_shift_u32(src_p->cycle, 8u, 0xffu);
    dst_p[6] |= pack_right_shift_u32(src_p->cycle, 16u, 0xffu);
    dst_p[7] |= pack_right_shift_u32(src_p->cycle, 24u, 0xffu);

    return (8);
}

int beamrig_emcy_controller_unpack(
    struct beamrig_emcy_controller_t *dst_p,
    const uint8_t *src_p,
    size_t size)
{
    if (size < 8u) {
        return (-EINVAL);
    }

    dst_p->fault = unpack_right_shift_u8(src_p[0], 0u, 0xffu);
    dst_p->severity = unpack_right_shift_u8(src_p[1], 0u, 0xffu);
    dst_p->detail = unpack_right_shift_u16(src_p[2], 0u, 0xffu);
    dst_p->detail |= unpack_left_shift_u16(src_p[3], 8u, 0xffu);
    dst_p->cycle = unpack_right_shift_u32(src_p[4], 0u, 0xffu);
    dst_p->cycle |= unpack_left_shift_u32(src_p[5], 8u, 0xffu);
    dst_p->cycle |= unpack_left_shift_u32(src_p[6], 16u, 0xffu);
    dst_p->cycle |= unpack_left_shift_u32(src_p[7], 24u, 0xffu);

    return (0);
}

int beamrig_emcy_controller_init(struct beamrig_emcy_controller_t *msg_p)
{
    if (msg_p == NULL) return -1;

    memset(msg_p, 0, sizeof(struct beamrig_emcy_controller_t));

    return 0;
}

uint8_t beamrig_emcy_controller_fault_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_emcy_controller_fault_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_emcy_controller_fault_is_in_range(uint8_t value)
{
    return (value <= 18u);
}

bool beamrig_emcy_controller_fault_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 18.0));
}

uint8_t beamrig_emcy_controller_severity_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_emcy_controller_severity_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_emcy_controller_severity_is_in_range(uint8_t value)
{
    return (value <= 2u);
}

bool beamrig_emcy_controller_severity_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 2.0));
}

uint16_t beamrig_emcy_controller_detail_encode(double value)
{
    return (uint16_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_emcy_controller_detail_decode(uint16_t value)
{
    return ((double)value);
}

bool beamrig_emcy_controller_detail_is_in_range(uint16_t value)
{
    (void)value;

    return (true);
}

bool beamrig_emcy_controller_detail_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 65535.0));
}

uint32_t beamrig_emcy_controller_cycle_encode(double value)
{
    return (uint32_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_emcy_controller_cycle_decode(uint32_t value)
{
    return ((double)value);
}

bool beamrig_emcy_controller_cycle_is_in_range(uint32_t value)
{
    (void)value;

    return (true);
}

bool beamrig_emcy_controller_cycle_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 4294967295.0));
}

int beamrig_emcy_drive_pack(
    uint8_t *dst_p,
    const struct beamrig_emcy_drive_t *src_p,
    size_t size)
{
    if (size < 8u) {
        return (-EINVAL);
    }

    memset(&dst_p[0], 0, 8);

    dst_p[0] |= pack_left_shift_u8(src_p->fault, 0u, 0xffu);
    dst_p[1] |= pack_left_shift_u8(src_p->severity, 0u, 0xffu);
    dst_p[2] |= pack_left_shift_u16(src_p->detail, 0u, 0xffu);
    dst_p[3] |= pack_right_shift_u16(src_p->detail, 8u, 0xffu);
    dst_p[4] |= pack_left_shift_u32(src_p->cycle, 0u, 0xffu);
    dst_p[5] |= pack_right_shift_u32(src_p->cycle, 8u, 0xffu);
    dst_p[6] |= pack_right_shift_u32(src_p->cycle, 16u, 0xffu);
    dst_p[7] |= pack_right_shift_u32(src_p->cycle, 24u, 0xffu);

    return (8);
}

int beamrig_emcy_drive_unpack(
    struct beamrig_emcy_drive_t *dst_p,
    const uint8_t *src_p,
    size_t size)
{
    if (size < 8u) {
        return (-EINVAL);
    }

    dst_p->fault = unpack_right_shift_u8(src_p[0], 0u, 0xffu);
    dst_p->severity = unpack_right_shift_u8(src_p[1], 0u, 0xffu);
    dst_p->detail = unpack_right_shift_u16(src_p[2], 0u, 0xffu);
    dst_p->detail |= unpack_left_shift_u16(src_p[3], 8u, 0xffu);
    dst_p->cycle = unpack_right_shift_u32(src_p[4], 0u, 0xffu);
    dst_p->cycle |= unpack_left_shift_u32(src_p[5], 8u, 0xffu);
    dst_p->cycle |= unpack_left_shift_u32(src_p[6], 16u, 0xffu);
    dst_p->cycle |= unpack_left_shift_u32(src_p[7], 24u, 0xffu);

    return (0);
}

int beamrig_emcy_drive_init(struct beamrig_emcy_drive_t *msg_p)
{
    if (msg_p == NULL) return -1;

    memset(msg_p, 0, sizeof(struct beamrig_emcy_drive_t));

    return 0;
}

uint8_t beamrig_emcy_drive_fault_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_emcy_drive_fault_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_emcy_drive_fault_is_in_range(uint8_t value)
{
    return (value <= 18u);
}

bool beamrig_emcy_drive_fault_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 18.0));
}

uint8_t beamrig_emcy_drive_severity_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_emcy_drive_severity_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_emcy_drive_severity_is_in_range(uint8_t value)
{
    return (value <= 2u);
}

bool beamrig_emcy_drive_severity_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 2.0));
}

uint16_t beamrig_emcy_drive_detail_encode(double value)
{
    return (uint16_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_emcy_drive_detail_decode(uint16_t value)
{
    return ((double)value);
}

bool beamrig_emcy_drive_detail_is_in_range(uint16_t value)
{
    (void)value;

    return (true);
}

bool beamrig_emcy_drive_detail_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 65535.0));
}

uint32_t beamrig_emcy_drive_cycle_encode(double value)
{
    return (uint32_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_emcy_drive_cycle_decode(uint32_t value)
{
    return ((double)value);
}

bool beamrig_emcy_drive_cycle_is_in_range(uint32_t value)
{
    (void)value;

    return (true);
}

bool beamrig_emcy_drive_cycle_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 4294967295.0));
}

int beamrig_emcy_tip_sensor_pack(
    uint8_t *dst_p,
    const struct beamrig_emcy_tip_sensor_t *src_p,
    size_t size)
{
    if (size < 8u) {
        return (-EINVAL);
    }

    memset(&dst_p[0], 0, 8);

    dst_p[0] |= pack_left_shift_u8(src_p->fault, 0u, 0xffu);
    dst_p[1] |= pack_left_shift_u8(src_p->severity, 0u, 0xffu);
    dst_p[2] |= pack_left_shift_u16(src_p->detail, 0u, 0xffu);
    dst_p[3] |= pack_right_shift_u16(src_p->detail, 8u, 0xffu);
    dst_p[4] |= pack_left_shift_u32(src_p->cycle, 0u, 0xffu);
    dst_p[5] |= pack_right_shift_u32(src_p->cycle, 8u, 0xffu);
    dst_p[6] |= pack_right_shift_u32(src_p->cycle, 16u, 0xffu);
    dst_p[7] |= pack_right_shift_u32(src_p->cycle, 24u, 0xffu);

    return (8);
}

int beamrig_emcy_tip_sensor_unpack(
    struct beamrig_emcy_tip_sensor_t *dst_p,
    const uint8_t *src_p,
    size_t size)
{
    if (size < 8u) {
        return (-EINVAL);
    }

    dst_p->fault = unpack_right_shift_u8(src_p[0], 0u, 0xffu);
    dst_p->severity = unpack_right_shift_u8(src_p[1], 0u, 0xffu);
    dst_p->detail = unpack_right_shift_u16(src_p[2], 0u, 0xffu);
    dst_p->detail |= unpack_left_shift_u16(src_p[3], 8u, 0xffu);
    dst_p->cycle = unpack_right_shift_u32(src_p[4], 0u, 0xffu);
    dst_p->cycle |= unpack_left_shift_u32(src_p[5], 8u, 0xffu);
    dst_p->cycle |= unpack_left_shift_u32(src_p[6], 16u, 0xffu);
    dst_p->cycle |= unpack_left_shift_u32(src_p[7], 24u, 0xffu);

    return (0);
}

int beamrig_emcy_tip_sensor_init(struct beamrig_emcy_tip_sensor_t *msg_p)
{
    if (msg_p == NULL) return -1;

    memset(msg_p, 0, sizeof(struct beamrig_emcy_tip_sensor_t));

    return 0;
}

uint8_t beamrig_emcy_tip_sensor_fault_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_emcy_tip_sensor_fault_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_emcy_tip_sensor_fault_is_in_range(uint8_t value)
{
    return (value <= 18u);
}

bool beamrig_emcy_tip_sensor_fault_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 18.0));
}

uint8_t beamrig_emcy_tip_sensor_severity_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_emcy_tip_sensor_severity_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_emcy_tip_sensor_severity_is_in_range(uint8_t value)
{
    return (value <= 2u);
}

bool beamrig_emcy_tip_sensor_severity_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 2.0));
}

uint16_t beamrig_emcy_tip_sensor_detail_encode(double value)
{
    return (uint16_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_emcy_tip_sensor_detail_decode(uint16_t value)
{
    return ((double)value);
}

bool beamrig_emcy_tip_sensor_detail_is_in_range(uint16_t value)
{
    (void)value;

    return (true);
}

bool beamrig_emcy_tip_sensor_detail_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 65535.0));
}

uint32_t beamrig_emcy_tip_sensor_cycle_encode(double value)
{
    return (uint32_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_emcy_tip_sensor_cycle_decode(uint32_t value)
{
    return ((double)value);
}

bool beamrig_emcy_tip_sensor_cycle_is_in_range(uint32_t value)
{
    (void)value;

    return (true);
}

bool beamrig_emcy_tip_sensor_cycle_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 4294967295.0));
}

int beamrig_tip_sensor_pack(
    uint8_t *dst_p,
    const struct beamrig_tip_sensor_t *src_p,
    size_t size)
{
    uint32_t tip_displacement;
    uint32_t tip_rotation;

    if (size < 8u) {
        return (-EINVAL);
    }

    memset(&dst_p[0], 0, 8);

    dst_p[0] |= pack_left_shift_u8(src_p->crc, 0u, 0xffu);
    dst_p[1] |= pack_left_shift_u8(src_p->counter, 0u, 0x0fu);
    dst_p[1] |= pack_left_shift_u8(src_p->tip_displacement_saturated, 4u, 0x10u);
    dst_p[1] |= pack_left_shift_u8(src_p->tip_rotation_saturated, 5u, 0x20u);
    tip_displacement = (uint32_t)src_p->tip_displacement;
    dst_p[2] |= pack_left_shift_u32(tip_displacement, 0u, 0xffu);
    dst_p[3] |= pack_right_shift_u32(tip_displacement, 8u, 0xffu);
    dst_p[4] |= pack_right_shift_u32(tip_displacement, 16u, 0xffu);
    tip_rotation = (uint32_t)src_p->tip_rotation;
    dst_p[5] |= pack_left_shift_u32(tip_rotation, 0u, 0xffu);
    dst_p[6] |= pack_right_shift_u32(tip_rotation, 8u, 0xffu);
    dst_p[7] |= pack_right_shift_u32(tip_rotation, 16u, 0xffu);

    return (8);
}

int beamrig_tip_sensor_unpack(
    struct beamrig_tip_sensor_t *dst_p,
    const uint8_t *src_p,
    size_t size)
{
    uint32_t tip_displacement;
    uint32_t tip_rotation;

    if (size < 8u) {
        return (-EINVAL);
    }

    dst_p->crc = unpack_right_shift_u8(src_p[0], 0u, 0xffu);
    dst_p->counter = unpack_right_shift_u8(src_p[1], 0u, 0x0fu);
    dst_p->tip_displacement_saturated = unpack_right_shift_u8(src_p[1], 4u, 0x10u);
    dst_p->tip_rotation_saturated = unpack_right_shift_u8(src_p[1], 5u, 0x20u);
    tip_displacement = unpack_right_shift_u32(src_p[2], 0u, 0xffu);
    tip_displacement |= unpack_left_shift_u32(src_p[3], 8u, 0xffu);
    tip_displacement |= unpack_left_shift_u32(src_p[4], 16u, 0xffu);

    if ((tip_displacement & (1u << 23)) != 0u) {
        tip_displacement |= 0xff000000u;
    }

    dst_p->tip_displacement = (int32_t)tip_displacement;
    tip_rotation = unpack_right_shift_u32(src_p[5], 0u, 0xffu);
    tip_rotation |= unpack_left_shift_u32(src_p[6], 8u, 0xffu);
    tip_rotation |= unpack_left_shift_u32(src_p[7], 16u, 0xffu);

    if ((tip_rotation & (1u << 23)) != 0u) {
        tip_rotation |= 0xff000000u;
    }

    dst_p->tip_rotation = (int32_t)tip_rotation;

    return (0);
}

int beamrig_tip_sensor_init(struct beamrig_tip_sensor_t *msg_p)
{
    if (msg_p == NULL) return -1;

    memset(msg_p, 0, sizeof(struct beamrig_tip_sensor_t));

    return 0;
}

uint8_t beamrig_tip_sensor_crc_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_tip_sensor_crc_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_tip_sensor_crc_is_in_range(uint8_t value)
{
    (void)value;

    return (true);
}

bool beamrig_tip_sensor_crc_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 255.0));
}

uint8_t beamrig_tip_sensor_counter_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_tip_sensor_counter_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_tip_sensor_counter_is_in_range(uint8_t value)
{
    return (value <= 15u);
}

bool beamrig_tip_sensor_counter_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 15.0));
}

uint8_t beamrig_tip_sensor_tip_displacement_saturated_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_tip_sensor_tip_displacement_saturated_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_tip_sensor_tip_displacement_saturated_is_in_range(uint8_t value)
{
    return (value <= 1u);
}

bool beamrig_tip_sensor_tip_displacement_saturated_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 1.0));
}

uint8_t beamrig_tip_sensor_tip_rotation_saturated_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_tip_sensor_tip_rotation_saturated_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_tip_sensor_tip_rotation_saturated_is_in_range(uint8_t value)
{
    return (value <= 1u);
}

bool beamrig_tip_sensor_tip_rotation_saturated_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 1.0));
}

int32_t beamrig_tip_sensor_tip_displacement_encode(double value)
{
    return (int32_t)(round(value / 1e-06));
}

double beamrig_tip_sensor_tip_displacement_decode(int32_t value)
{
    return ((double)value * 1e-06);
}

bool beamrig_tip_sensor_tip_displacement_is_in_range(int32_t value)
{
    return ((value >= -8000000) && (value <= 8000000));
}

bool beamrig_tip_sensor_tip_displacement_is_in_phys_range(double value)
{
    return ((value >= -8.0) && (value <= 8.0));
}

int32_t beamrig_tip_sensor_tip_rotation_encode(double value)
{
    return (int32_t)(round(value / 1e-06));
}

double beamrig_tip_sensor_tip_rotation_decode(int32_t value)
{
    return ((double)value * 1e-06);
}

bool beamrig_tip_sensor_tip_rotation_is_in_range(int32_t value)
{
    return ((value >= -1570796) && (value <= 1570796));
}

bool beamrig_tip_sensor_tip_rotation_is_in_phys_range(double value)
{
    return ((value >= -1.570796) && (value <= 1.570796));
}

int beamrig_tip_rate_pack(
    uint8_t *dst_p,
    const struct beamrig_tip_rate_t *src_p,
    size_t size)
{
    uint32_t tip_velocity;

    if (size < 8u) {
        return (-EINVAL);
    }

    memset(&dst_p[0], 0, 8);

    dst_p[0] |= pack_left_shift_u8(src_p->crc, 0u, 0xffu);
    dst_p[1] |= pack_left_shift_u8(src_p->counter, 0u, 0x0fu);
    dst_p[1] |= pack_left_shift_u8(src_p->tip_velocity_saturated, 4u, 0x10u);
    tip_velocity = (uint32_t)src_p->tip_velocity;
    dst_p[2] |= pack_left_shift_u32(tip_velocity, 0u, 0xffu);
    dst_p[3] |= pack_right_shift_u32(tip_velocity, 8u, 0xffu);
    dst_p[4] |= pack_right_shift_u32(tip_velocity, 16u, 0xffu);

    return (8);
}

int beamrig_tip_rate_unpack(
    struct beamrig_tip_rate_t *dst_p,
    const uint8_t *src_p,
    size_t size)
{
    uint32_t tip_velocity;

    if (size < 8u) {
        return (-EINVAL);
    }

    dst_p->crc = unpack_right_shift_u8(src_p[0], 0u, 0xffu);
    dst_p->counter = unpack_right_shift_u8(src_p[1], 0u, 0x0fu);
    dst_p->tip_velocity_saturated = unpack_right_shift_u8(src_p[1], 4u, 0x10u);
    tip_velocity = unpack_right_shift_u32(src_p[2], 0u, 0xffu);
    tip_velocity |= unpack_left_shift_u32(src_p[3], 8u, 0xffu);
    tip_velocity |= unpack_left_shift_u32(src_p[4], 16u, 0xffu);

    if ((tip_velocity & (1u << 23)) != 0u) {
        tip_velocity |= 0xff000000u;
    }

    dst_p->tip_velocity = (int32_t)tip_velocity;

    return (0);
}

int beamrig_tip_rate_init(struct beamrig_tip_rate_t *msg_p)
{
    if (msg_p == NULL) return -1;

    memset(msg_p, 0, sizeof(struct beamrig_tip_rate_t));

    return 0;
}

uint8_t beamrig_tip_rate_crc_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_tip_rate_crc_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_tip_rate_crc_is_in_range(uint8_t value)
{
    (void)value;

    return (true);
}

bool beamrig_tip_rate_crc_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 255.0));
}

uint8_t beamrig_tip_rate_counter_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_tip_rate_counter_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_tip_rate_counter_is_in_range(uint8_t value)
{
    return (value <= 15u);
}

bool beamrig_tip_rate_counter_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 15.0));
}

uint8_t beamrig_tip_rate_tip_velocity_saturated_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_tip_rate_tip_velocity_saturated_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_tip_rate_tip_velocity_saturated_is_in_range(uint8_t value)
{
    return (value <= 1u);
}

bool beamrig_tip_rate_tip_velocity_saturated_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 1.0));
}

int32_t beamrig_tip_rate_tip_velocity_encode(double value)
{
    return (int32_t)(round(value / 1e-06));
}

double beamrig_tip_rate_tip_velocity_decode(int32_t value)
{
    return ((double)value * 1e-06);
}

bool beamrig_tip_rate_tip_velocity_is_in_range(int32_t value)
{
    return ((value >= -8000000) && (value <= 8000000));
}

bool beamrig_tip_rate_tip_velocity_is_in_phys_range(double value)
{
    return ((value >= -8.0) && (value <= 8.0));
}

int beamrig_base_encoder_pack(
    uint8_t *dst_p,
    const struct beamrig_base_encoder_t *src_p,
    size_t size)
{
    uint32_t base_position;
    uint32_t base_velocity;

    if (size < 8u) {
        return (-EINVAL);
    }

    memset(&dst_p[0], 0, 8);

    dst_p[0] |= pack_left_shift_u8(src_p->crc, 0u, 0xffu);
    dst_p[1] |= pack_left_shift_u8(src_p->counter, 0u, 0x0fu);
    dst_p[1] |= pack_left_shift_u8(src_p->base_position_saturated, 4u, 0x10u);
    dst_p[1] |= pack_left_shift_u8(src_p->base_velocity_saturated, 5u, 0x20u);
    base_position = (uint32_t)src_p->base_position;
    dst_p[2] |= pack_left_shift_u32(base_position, 0u, 0xffu);
    dst_p[3] |= pack_right_shift_u32(base_position, 8u, 0xffu);
    dst_p[4] |= pack_right_shift_u32(base_position, 16u, 0xffu);
    base_velocity = (uint32_t)src_p->base_velocity;
    dst_p[5] |= pack_left_shift_u32(base_velocity, 0u, 0xffu);
    dst_p[6] |= pack_right_shift_u32(base_velocity, 8u, 0xffu);
    dst_p[7] |= pack_right_shift_u32(base_velocity, 16u, 0xffu);

    return (8);
}

int beamrig_base_encoder_unpack(
    struct beamrig_base_encoder_t *dst_p,
    const uint8_t *src_p,
    size_t size)
{
    uint32_t base_position;
    uint32_t base_velocity;

    if (size < 8u) {
        return (-EINVAL);
    }

    dst_p->crc = unpack_right_shift_u8(src_p[0], 0u, 0xffu);
    dst_p->counter = unpack_right_shift_u8(src_p[1], 0u, 0x0fu);
    dst_p->base_position_saturated = unpack_right_shift_u8(src_p[1], 4u, 0x10u);
    dst_p->base_velocity_saturated = unpack_right_shift_u8(src_p[1], 5u, 0x20u);
    base_position = unpack_right_shift_u32(src_p[2], 0u, 0xffu);
    base_position |= unpack_left_shift_u32(src_p[3], 8u, 0xffu);
    base_position |= unpack_left_shift_u32(src_p[4], 16u, 0xffu);

    if ((base_position & (1u << 23)) != 0u) {
        base_position |= 0xff000000u;
    }

    dst_p->base_position = (int32_t)base_position;
    base_velocity = unpack_right_shift_u32(src_p[5], 0u, 0xffu);
    base_velocity |= unpack_left_shift_u32(src_p[6], 8u, 0xffu);
    base_velocity |= unpack_left_shift_u32(src_p[7], 16u, 0xffu);

    if ((base_velocity & (1u << 23)) != 0u) {
        base_velocity |= 0xff000000u;
    }

    dst_p->base_velocity = (int32_t)base_velocity;

    return (0);
}

int beamrig_base_encoder_init(struct beamrig_base_encoder_t *msg_p)
{
    if (msg_p == NULL) return -1;

    memset(msg_p, 0, sizeof(struct beamrig_base_encoder_t));

    return 0;
}

uint8_t beamrig_base_encoder_crc_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_base_encoder_crc_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_base_encoder_crc_is_in_range(uint8_t value)
{
    (void)value;

    return (true);
}

bool beamrig_base_encoder_crc_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 255.0));
}

uint8_t beamrig_base_encoder_counter_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_base_encoder_counter_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_base_encoder_counter_is_in_range(uint8_t value)
{
    return (value <= 15u);
}

bool beamrig_base_encoder_counter_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 15.0));
}

uint8_t beamrig_base_encoder_base_position_saturated_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_base_encoder_base_position_saturated_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_base_encoder_base_position_saturated_is_in_range(uint8_t value)
{
    return (value <= 1u);
}

bool beamrig_base_encoder_base_position_saturated_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 1.0));
}

uint8_t beamrig_base_encoder_base_velocity_saturated_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_base_encoder_base_velocity_saturated_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_base_encoder_base_velocity_saturated_is_in_range(uint8_t value)
{
    return (value <= 1u);
}

bool beamrig_base_encoder_base_velocity_saturated_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 1.0));
}

int32_t beamrig_base_encoder_base_position_encode(double value)
{
    return (int32_t)(round(value / 1e-06));
}

double beamrig_base_encoder_base_position_decode(int32_t value)
{
    return ((double)value * 1e-06);
}

bool beamrig_base_encoder_base_position_is_in_range(int32_t value)
{
    return ((value >= -8000000) && (value <= 8000000));
}

bool beamrig_base_encoder_base_position_is_in_phys_range(double value)
{
    return ((value >= -8.0) && (value <= 8.0));
}

int32_t beamrig_base_encoder_base_velocity_encode(double value)
{
    return (int32_t)(round(value / 1e-06));
}

double beamrig_base_encoder_base_velocity_decode(int32_t value)
{
    return ((double)value * 1e-06);
}

bool beamrig_base_encoder_base_velocity_is_in_range(int32_t value)
{
    return ((value >= -8000000) && (value <= 8000000));
}

bool beamrig_base_encoder_base_velocity_is_in_phys_range(double value)
{
    return ((value >= -8.0) && (value <= 8.0));
}

int beamrig_force_command_pack(
    uint8_t *dst_p,
    const struct beamrig_force_command_t *src_p,
    size_t size)
{
    uint32_t force;

    if (size < 8u) {
        return (-EINVAL);
    }

    memset(&dst_p[0], 0, 8);

    dst_p[0] |= pack_left_shift_u8(src_p->crc, 0u, 0xffu);
    dst_p[1] |= pack_left_shift_u8(src_p->counter, 0u, 0x0fu);
    force = (uint32_t)src_p->force;
    dst_p[2] |= pack_left_shift_u32(force, 0u, 0xffu);
    dst_p[3] |= pack_right_shift_u32(force, 8u, 0xffu);
    dst_p[4] |= pack_right_shift_u32(force, 16u, 0xffu);
    dst_p[5] |= pack_right_shift_u32(force, 24u, 0xffu);
    dst_p[6] |= pack_left_shift_u16(src_p->cycle, 0u, 0xffu);
    dst_p[7] |= pack_right_shift_u16(src_p->cycle, 8u, 0xffu);

    return (8);
}

int beamrig_force_command_unpack(
    struct beamrig_force_command_t *dst_p,
    const uint8_t *src_p,
    size_t size)
{
    uint32_t force;

    if (size < 8u) {
        return (-EINVAL);
    }

    dst_p->crc = unpack_right_shift_u8(src_p[0], 0u, 0xffu);
    dst_p->counter = unpack_right_shift_u8(src_p[1], 0u, 0x0fu);
    force = unpack_right_shift_u32(src_p[2], 0u, 0xffu);
    force |= unpack_left_shift_u32(src_p[3], 8u, 0xffu);
    force |= unpack_left_shift_u32(src_p[4], 16u, 0xffu);
    force |= unpack_left_shift_u32(src_p[5], 24u, 0xffu);
    dst_p->force = (int32_t)force;
    dst_p->cycle = unpack_right_shift_u16(src_p[6], 0u, 0xffu);
    dst_p->cycle |= unpack_left_shift_u16(src_p[7], 8u, 0xffu);

    return (0);
}

int beamrig_force_command_init(struct beamrig_force_command_t *msg_p)
{
    if (msg_p == NULL) return -1;

    memset(msg_p, 0, sizeof(struct beamrig_force_command_t));

    return 0;
}

uint8_t beamrig_force_command_crc_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_force_command_crc_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_force_command_crc_is_in_range(uint8_t value)
{
    (void)value;

    return (true);
}

bool beamrig_force_command_crc_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 255.0));
}

uint8_t beamrig_force_command_counter_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_force_command_counter_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_force_command_counter_is_in_range(uint8_t value)
{
    return (value <= 15u);
}

bool beamrig_force_command_counter_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 15.0));
}

int32_t beamrig_force_command_force_encode(double value)
{
    return (int32_t)(round(value / 0.001));
}

double beamrig_force_command_force_decode(int32_t value)
{
    return ((double)value * 0.001);
}

bool beamrig_force_command_force_is_in_range(int32_t value)
{
    return ((value >= -10000000) && (value <= 10000000));
}

bool beamrig_force_command_force_is_in_phys_range(double value)
{
    return ((value >= -10000.0) && (value <= 10000.0));
}

uint16_t beamrig_force_command_cycle_encode(double value)
{
    return (uint16_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_force_command_cycle_decode(uint16_t value)
{
    return ((double)value);
}

bool beamrig_force_command_cycle_is_in_range(uint16_t value)
{
    (void)value;

    return (true);
}

bool beamrig_force_command_cycle_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 65535.0));
}

int beamrig_drive_status_pack(
    uint8_t *dst_p,
    const struct beamrig_drive_status_t *src_p,
    size_t size)
{
    uint32_t applied_force;

    if (size < 8u) {
        return (-EINVAL);
    }

    memset(&dst_p[0], 0, 8);

    dst_p[0] |= pack_left_shift_u8(src_p->crc, 0u, 0xffu);
    dst_p[1] |= pack_left_shift_u8(src_p->counter, 0u, 0x0fu);
    dst_p[1] |= pack_left_shift_u8(src_p->limited, 4u, 0x10u);
    dst_p[1] |= pack_left_shift_u8(src_p->armed, 5u, 0x20u);
    dst_p[2] |= pack_left_shift_u8(src_p->state, 0u, 0xffu);
    dst_p[3] |= pack_left_shift_u8(src_p->fault, 0u, 0xffu);
    applied_force = (uint32_t)src_p->applied_force;
    dst_p[4] |= pack_left_shift_u32(applied_force, 0u, 0xffu);
    dst_p[5] |= pack_right_shift_u32(applied_force, 8u, 0xffu);
    dst_p[6] |= pack_right_shift_u32(applied_force, 16u, 0xffu);
    dst_p[7] |= pack_right_shift_u32(applied_force, 24u, 0xffu);

    return (8);
}

int beamrig_drive_status_unpack(
    struct beamrig_drive_status_t *dst_p,
    const uint8_t *src_p,
    size_t size)
{
    uint32_t applied_force;

    if (size < 8u) {
        return (-EINVAL);
    }

    dst_p->crc = unpack_right_shift_u8(src_p[0], 0u, 0xffu);
    dst_p->counter = unpack_right_shift_u8(src_p[1], 0u, 0x0fu);
    dst_p->limited = unpack_right_shift_u8(src_p[1], 4u, 0x10u);
    dst_p->armed = unpack_right_shift_u8(src_p[1], 5u, 0x20u);
    dst_p->state = unpack_right_shift_u8(src_p[2], 0u, 0xffu);
    dst_p->fault = unpack_right_shift_u8(src_p[3], 0u, 0xffu);
    applied_force = unpack_right_shift_u32(src_p[4], 0u, 0xffu);
    applied_force |= unpack_left_shift_u32(src_p[5], 8u, 0xffu);
    applied_force |= unpack_left_shift_u32(src_p[6], 16u, 0xffu);
    applied_force |= unpack_left_shift_u32(src_p[7], 24u, 0xffu);
    dst_p->applied_force = (int32_t)applied_force;

    return (0);
}

int beamrig_drive_status_init(struct beamrig_drive_status_t *msg_p)
{
    if (msg_p == NULL) return -1;

    memset(msg_p, 0, sizeof(struct beamrig_drive_status_t));

    return 0;
}

uint8_t beamrig_drive_status_crc_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_drive_status_crc_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_drive_status_crc_is_in_range(uint8_t value)
{
    (void)value;

    return (true);
}

bool beamrig_drive_status_crc_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 255.0));
}

uint8_t beamrig_drive_status_counter_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_drive_status_counter_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_drive_status_counter_is_in_range(uint8_t value)
{
    return (value <= 15u);
}

bool beamrig_drive_status_counter_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 15.0));
}

uint8_t beamrig_drive_status_limited_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_drive_status_limited_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_drive_status_limited_is_in_range(uint8_t value)
{
    return (value <= 1u);
}

bool beamrig_drive_status_limited_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 1.0));
}

uint8_t beamrig_drive_status_armed_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_drive_status_armed_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_drive_status_armed_is_in_range(uint8_t value)
{
    return (value <= 1u);
}

bool beamrig_drive_status_armed_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 1.0));
}

uint8_t beamrig_drive_status_state_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_drive_status_state_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_drive_status_state_is_in_range(uint8_t value)
{
    return (value <= 2u);
}

bool beamrig_drive_status_state_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 2.0));
}

uint8_t beamrig_drive_status_fault_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_drive_status_fault_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_drive_status_fault_is_in_range(uint8_t value)
{
    return (value <= 18u);
}

bool beamrig_drive_status_fault_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 18.0));
}

int32_t beamrig_drive_status_applied_force_encode(double value)
{
    return (int32_t)(round(value / 0.001));
}

double beamrig_drive_status_applied_force_decode(int32_t value)
{
    return ((double)value * 0.001);
}

bool beamrig_drive_status_applied_force_is_in_range(int32_t value)
{
    return ((value >= -10000000) && (value <= 10000000));
}

bool beamrig_drive_status_applied_force_is_in_phys_range(double value)
{
    return ((value >= -10000.0) && (value <= 10000.0));
}

int beamrig_drive_control_pack(
    uint8_t *dst_p,
    const struct beamrig_drive_control_t *src_p,
    size_t size)
{
    if (size < 8u) {
        return (-EINVAL);
    }

    memset(&dst_p[0], 0, 8);

    dst_p[0] |= pack_left_shift_u8(src_p->crc, 0u, 0xffu);
    dst_p[1] |= pack_left_shift_u8(src_p->counter, 0u, 0x0fu);
    dst_p[2] |= pack_left_shift_u8(src_p->request, 0u, 0xffu);

    return (8);
}

int beamrig_drive_control_unpack(
    struct beamrig_drive_control_t *dst_p,
    const uint8_t *src_p,
    size_t size)
{
    if (size < 8u) {
        return (-EINVAL);
    }

    dst_p->crc = unpack_right_shift_u8(src_p[0], 0u, 0xffu);
    dst_p->counter = unpack_right_shift_u8(src_p[1], 0u, 0x0fu);
    dst_p->request = unpack_right_shift_u8(src_p[2], 0u, 0xffu);

    return (0);
}

int beamrig_drive_control_init(struct beamrig_drive_control_t *msg_p)
{
    if (msg_p == NULL) return -1;

    memset(msg_p, 0, sizeof(struct beamrig_drive_control_t));

    return 0;
}

uint8_t beamrig_drive_control_crc_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_drive_control_crc_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_drive_control_crc_is_in_range(uint8_t value)
{
    (void)value;

    return (true);
}

bool beamrig_drive_control_crc_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 255.0));
}

uint8_t beamrig_drive_control_counter_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_drive_control_counter_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_drive_control_counter_is_in_range(uint8_t value)
{
    return (value <= 15u);
}

bool beamrig_drive_control_counter_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 15.0));
}

uint8_t beamrig_drive_control_request_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_drive_control_request_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_drive_control_request_is_in_range(uint8_t value)
{
    return ((value >= 1u) && (value <= 3u));
}

bool beamrig_drive_control_request_is_in_phys_range(double value)
{
    return ((value >= 1.0) && (value <= 3.0));
}

int beamrig_heartbeat_controller_pack(
    uint8_t *dst_p,
    const struct beamrig_heartbeat_controller_t *src_p,
    size_t size)
{
    if (size < 3u) {
        return (-EINVAL);
    }

    memset(&dst_p[0], 0, 3);

    dst_p[0] |= pack_left_shift_u8(src_p->state, 0u, 0xffu);
    dst_p[1] |= pack_left_shift_u8(src_p->protocol_version, 0u, 0xffu);
    dst_p[2] |= pack_left_shift_u8(src_p->counter, 0u, 0xffu);

    return (3);
}

int beamrig_heartbeat_controller_unpack(
    struct beamrig_heartbeat_controller_t *dst_p,
    const uint8_t *src_p,
    size_t size)
{
    if (size < 3u) {
        return (-EINVAL);
    }

    dst_p->state = unpack_right_shift_u8(src_p[0], 0u, 0xffu);
    dst_p->protocol_version = unpack_right_shift_u8(src_p[1], 0u, 0xffu);
    dst_p->counter = unpack_right_shift_u8(src_p[2], 0u, 0xffu);

    return (0);
}

int beamrig_heartbeat_controller_init(struct beamrig_heartbeat_controller_t *msg_p)
{
    if (msg_p == NULL) return -1;

    memset(msg_p, 0, sizeof(struct beamrig_heartbeat_controller_t));

    return 0;
}

uint8_t beamrig_heartbeat_controller_state_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_heartbeat_controller_state_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_heartbeat_controller_state_is_in_range(uint8_t value)
{
    return (value <= 127u);
}

bool beamrig_heartbeat_controller_state_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 127.0));
}

uint8_t beamrig_heartbeat_controller_protocol_version_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_heartbeat_controller_protocol_version_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_heartbeat_controller_protocol_version_is_in_range(uint8_t value)
{
    return (value >= 1u);
}

bool beamrig_heartbeat_controller_protocol_version_is_in_phys_range(double value)
{
    return ((value >= 1.0) && (value <= 255.0));
}

uint8_t beamrig_heartbeat_controller_counter_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_heartbeat_controller_counter_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_heartbeat_controller_counter_is_in_range(uint8_t value)
{
    (void)value;

    return (true);
}

bool beamrig_heartbeat_controller_counter_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 255.0));
}

int beamrig_heartbeat_drive_pack(
    uint8_t *dst_p,
    const struct beamrig_heartbeat_drive_t *src_p,
    size_t size)
{
    if (size < 3u) {
        return (-EINVAL);
    }

    memset(&dst_p[0], 0, 3);

    dst_p[0] |= pack_left_shift_u8(src_p->state, 0u, 0xffu);
    dst_p[1] |= pack_left_shift_u8(src_p->protocol_version, 0u, 0xffu);
    dst_p[2] |= pack_left_shift_u8(src_p->counter, 0u, 0xffu);

    return (3);
}

int beamrig_heartbeat_drive_unpack(
    struct beamrig_heartbeat_drive_t *dst_p,
    const uint8_t *src_p,
    size_t size)
{
    if (size < 3u) {
        return (-EINVAL);
    }

    dst_p->state = unpack_right_shift_u8(src_p[0], 0u, 0xffu);
    dst_p->protocol_version = unpack_right_shift_u8(src_p[1], 0u, 0xffu);
    dst_p->counter = unpack_right_shift_u8(src_p[2], 0u, 0xffu);

    return (0);
}

int beamrig_heartbeat_drive_init(struct beamrig_heartbeat_drive_t *msg_p)
{
    if (msg_p == NULL) return -1;

    memset(msg_p, 0, sizeof(struct beamrig_heartbeat_drive_t));

    return 0;
}

uint8_t beamrig_heartbeat_drive_state_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_heartbeat_drive_state_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_heartbeat_drive_state_is_in_range(uint8_t value)
{
    return (value <= 127u);
}

bool beamrig_heartbeat_drive_state_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 127.0));
}

uint8_t beamrig_heartbeat_drive_protocol_version_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_heartbeat_drive_protocol_version_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_heartbeat_drive_protocol_version_is_in_range(uint8_t value)
{
    return (value >= 1u);
}

bool beamrig_heartbeat_drive_protocol_version_is_in_phys_range(double value)
{
    return ((value >= 1.0) && (value <= 255.0));
}

uint8_t beamrig_heartbeat_drive_counter_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_heartbeat_drive_counter_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_heartbeat_drive_counter_is_in_range(uint8_t value)
{
    (void)value;

    return (true);
}

bool beamrig_heartbeat_drive_counter_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 255.0));
}

int beamrig_heartbeat_tip_sensor_pack(
    uint8_t *dst_p,
    const struct beamrig_heartbeat_tip_sensor_t *src_p,
    size_t size)
{
    if (size < 3u) {
        return (-EINVAL);
    }

    memset(&dst_p[0], 0, 3);

    dst_p[0] |= pack_left_shift_u8(src_p->state, 0u, 0xffu);
    dst_p[1] |= pack_left_shift_u8(src_p->protocol_version, 0u, 0xffu);
    dst_p[2] |= pack_left_shift_u8(src_p->counter, 0u, 0xffu);

    return (3);
}

int beamrig_heartbeat_tip_sensor_unpack(
    struct beamrig_heartbeat_tip_sensor_t *dst_p,
    const uint8_t *src_p,
    size_t size)
{
    if (size < 3u) {
        return (-EINVAL);
    }

    dst_p->state = unpack_right_shift_u8(src_p[0], 0u, 0xffu);
    dst_p->protocol_version = unpack_right_shift_u8(src_p[1], 0u, 0xffu);
    dst_p->counter = unpack_right_shift_u8(src_p[2], 0u, 0xffu);

    return (0);
}

int beamrig_heartbeat_tip_sensor_init(struct beamrig_heartbeat_tip_sensor_t *msg_p)
{
    if (msg_p == NULL) return -1;

    memset(msg_p, 0, sizeof(struct beamrig_heartbeat_tip_sensor_t));

    return 0;
}

uint8_t beamrig_heartbeat_tip_sensor_state_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_heartbeat_tip_sensor_state_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_heartbeat_tip_sensor_state_is_in_range(uint8_t value)
{
    return (value <= 127u);
}

bool beamrig_heartbeat_tip_sensor_state_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 127.0));
}

uint8_t beamrig_heartbeat_tip_sensor_protocol_version_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_heartbeat_tip_sensor_protocol_version_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_heartbeat_tip_sensor_protocol_version_is_in_range(uint8_t value)
{
    return (value >= 1u);
}

bool beamrig_heartbeat_tip_sensor_protocol_version_is_in_phys_range(double value)
{
    return ((value >= 1.0) && (value <= 255.0));
}

uint8_t beamrig_heartbeat_tip_sensor_counter_encode(double value)
{
    return (uint8_t)(cantools_unsigned_from_double(round(value)));
}

double beamrig_heartbeat_tip_sensor_counter_decode(uint8_t value)
{
    return ((double)value);
}

bool beamrig_heartbeat_tip_sensor_counter_is_in_range(uint8_t value)
{
    (void)value;

    return (true);
}

bool beamrig_heartbeat_tip_sensor_counter_is_in_phys_range(double value)
{
    return ((value >= 0.0) && (value <= 255.0));
}
