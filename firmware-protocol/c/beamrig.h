/**
 * @file beamrig.h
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

#ifndef BEAMRIG_H
#define BEAMRIG_H

#ifdef __cplusplus
extern "C" {
#endif

#include <stdint.h>
#include <stdbool.h>
#include <stddef.h>

#ifndef EINVAL
#    define EINVAL 22
#endif

/* Frame ids. */
#define BEAMRIG_ESTOP_FRAME_ID (0x01u)
#define BEAMRIG_SYNC_FRAME_ID (0x10u)
#define BEAMRIG_EMCY_CONTROLLER_FRAME_ID (0x81u)
#define BEAMRIG_EMCY_DRIVE_FRAME_ID (0x82u)
#define BEAMRIG_EMCY_TIP_SENSOR_FRAME_ID (0x83u)
#define BEAMRIG_TIP_SENSOR_FRAME_ID (0x100u)
#define BEAMRIG_TIP_RATE_FRAME_ID (0x101u)
#define BEAMRIG_BASE_ENCODER_FRAME_ID (0x110u)
#define BEAMRIG_FORCE_COMMAND_FRAME_ID (0x120u)
#define BEAMRIG_DRIVE_STATUS_FRAME_ID (0x130u)
#define BEAMRIG_DRIVE_CONTROL_FRAME_ID (0x140u)
#define BEAMRIG_HEARTBEAT_CONTROLLER_FRAME_ID (0x701u)
#define BEAMRIG_HEARTBEAT_DRIVE_FRAME_ID (0x702u)
#define BEAMRIG_HEARTBEAT_TIP_SENSOR_FRAME_ID (0x703u)

/* Frame lengths in bytes. */
#define BEAMRIG_ESTOP_LENGTH (2u)
#define BEAMRIG_SYNC_LENGTH (6u)
#define BEAMRIG_EMCY_CONTROLLER_LENGTH (8u)
#define BEAMRIG_EMCY_DRIVE_LENGTH (8u)
#define BEAMRIG_EMCY_TIP_SENSOR_LENGTH (8u)
#define BEAMRIG_TIP_SENSOR_LENGTH (8u)
#define BEAMRIG_TIP_RATE_LENGTH (8u)
#define BEAMRIG_BASE_ENCODER_LENGTH (8u)
#define BEAMRIG_FORCE_COMMAND_LENGTH (8u)
#define BEAMRIG_DRIVE_STATUS_LENGTH (8u)
#define BEAMRIG_DRIVE_CONTROL_LENGTH (8u)
#define BEAMRIG_HEARTBEAT_CONTROLLER_LENGTH (3u)
#define BEAMRIG_HEARTBEAT_DRIVE_LENGTH (3u)
#define BEAMRIG_HEARTBEAT_TIP_SENSOR_LENGTH (3u)

/* Extended or standard frame types. */
#define BEAMRIG_ESTOP_IS_EXTENDED (0)
#define BEAMRIG_SYNC_IS_EXTENDED (0)
#define BEAMRIG_EMCY_CONTROLLER_IS_EXTENDED (0)
#define BEAMRIG_EMCY_DRIVE_IS_EXTENDED (0)
#define BEAMRIG_EMCY_TIP_SENSOR_IS_EXTENDED (0)
#define BEAMRIG_TIP_SENSOR_IS_EXTENDED (0)
#define BEAMRIG_TIP_RATE_IS_EXTENDED (0)
#define BEAMRIG_BASE_ENCODER_IS_EXTENDED (0)
#define BEAMRIG_FORCE_COMMAND_IS_EXTENDED (0)
#define BEAMRIG_DRIVE_STATUS_IS_EXTENDED (0)
#define BEAMRIG_DRIVE_CONTROL_IS_EXTENDED (0)
#define BEAMRIG_HEARTBEAT_CONTROLLER_IS_EXTENDED (0)
#define BEAMRIG_HEARTBEAT_DRIVE_IS_EXTENDED (0)
#define BEAMRIG_HEARTBEAT_TIP_SENSOR_IS_EXTENDED (0)

/* Frame cycle times in milliseconds. */
#define BEAMRIG_SYNC_CYCLE_TIME_MS (1u)
#define BEAMRIG_TIP_SENSOR_CYCLE_TIME_MS (1u)
#define BEAMRIG_TIP_RATE_CYCLE_TIME_MS (1u)
#define BEAMRIG_BASE_ENCODER_CYCLE_TIME_MS (1u)
#define BEAMRIG_FORCE_COMMAND_CYCLE_TIME_MS (1u)
#define BEAMRIG_DRIVE_STATUS_CYCLE_TIME_MS (1u)
#define BEAMRIG_HEARTBEAT_CONTROLLER_CYCLE_TIME_MS (100u)
#define BEAMRIG_HEARTBEAT_DRIVE_CYCLE_TIME_MS (100u)
#define BEAMRIG_HEARTBEAT_TIP_SENSOR_CYCLE_TIME_MS (100u)

/* Signal choices. */
#define BEAMRIG_ESTOP_REASON_NONE_CHOICE (0u)
#define BEAMRIG_ESTOP_REASON_COMMAND_TIMEOUT_CHOICE (1u)
#define BEAMRIG_ESTOP_REASON_COMMAND_OUT_OF_RANGE_CHOICE (2u)
#define BEAMRIG_ESTOP_REASON_EMERGENCY_STOP_CHOICE (3u)
#define BEAMRIG_ESTOP_REASON_HEARTBEAT_LOST_CHOICE (4u)
#define BEAMRIG_ESTOP_REASON_TRAVEL_LIMIT_CHOICE (5u)
#define BEAMRIG_ESTOP_REASON_OVERCURRENT_CHOICE (6u)
#define BEAMRIG_ESTOP_REASON_OVERTEMPERATURE_CHOICE (7u)
#define BEAMRIG_ESTOP_REASON_SENSOR_TIMEOUT_CHOICE (8u)
#define BEAMRIG_ESTOP_REASON_SENSOR_FAILURE_CHOICE (9u)
#define BEAMRIG_ESTOP_REASON_NON_FINITE_STATE_CHOICE (10u)
#define BEAMRIG_ESTOP_REASON_DRIVE_FAULT_CHOICE (11u)
#define BEAMRIG_ESTOP_REASON_ENABLE_REJECTED_CHOICE (12u)
#define BEAMRIG_ESTOP_REASON_INTERNAL_CHOICE (13u)
#define BEAMRIG_ESTOP_REASON_SYNC_TIMEOUT_CHOICE (14u)
#define BEAMRIG_ESTOP_REASON_DUPLICATE_NODE_CHOICE (15u)
#define BEAMRIG_ESTOP_REASON_PERIOD_MISMATCH_CHOICE (16u)
#define BEAMRIG_ESTOP_REASON_SECOND_MASTER_CHOICE (17u)
#define BEAMRIG_ESTOP_REASON_DRIVE_DISABLED_CHOICE (18u)

#define BEAMRIG_EMCY_CONTROLLER_FAULT_NONE_CHOICE (0u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_COMMAND_TIMEOUT_CHOICE (1u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_COMMAND_OUT_OF_RANGE_CHOICE (2u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_EMERGENCY_STOP_CHOICE (3u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_HEARTBEAT_LOST_CHOICE (4u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_TRAVEL_LIMIT_CHOICE (5u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_OVERCURRENT_CHOICE (6u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_OVERTEMPERATURE_CHOICE (7u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_SENSOR_TIMEOUT_CHOICE (8u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_SENSOR_FAILURE_CHOICE (9u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_NON_FINITE_STATE_CHOICE (10u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_DRIVE_FAULT_CHOICE (11u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_ENABLE_REJECTED_CHOICE (12u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_INTERNAL_CHOICE (13u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_SYNC_TIMEOUT_CHOICE (14u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_DUPLICATE_NODE_CHOICE (15u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_PERIOD_MISMATCH_CHOICE (16u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_SECOND_MASTER_CHOICE (17u)
#define BEAMRIG_EMCY_CONTROLLER_FAULT_DRIVE_DISABLED_CHOICE (18u)

#define BEAMRIG_EMCY_CONTROLLER_SEVERITY_CLEARED_CHOICE (0u)
#define BEAMRIG_EMCY_CONTROLLER_SEVERITY_WARNING_CHOICE (1u)
#define BEAMRIG_EMCY_CONTROLLER_SEVERITY_FAULT_CHOICE (2u)

#define BEAMRIG_EMCY_DRIVE_FAULT_NONE_CHOICE (0u)
#define BEAMRIG_EMCY_DRIVE_FAULT_COMMAND_TIMEOUT_CHOICE (1u)
#define BEAMRIG_EMCY_DRIVE_FAULT_COMMAND_OUT_OF_RANGE_CHOICE (2u)
#define BEAMRIG_EMCY_DRIVE_FAULT_EMERGENCY_STOP_CHOICE (3u)
#define BEAMRIG_EMCY_DRIVE_FAULT_HEARTBEAT_LOST_CHOICE (4u)
#define BEAMRIG_EMCY_DRIVE_FAULT_TRAVEL_LIMIT_CHOICE (5u)
#define BEAMRIG_EMCY_DRIVE_FAULT_OVERCURRENT_CHOICE (6u)
#define BEAMRIG_EMCY_DRIVE_FAULT_OVERTEMPERATURE_CHOICE (7u)
#define BEAMRIG_EMCY_DRIVE_FAULT_SENSOR_TIMEOUT_CHOICE (8u)
#define BEAMRIG_EMCY_DRIVE_FAULT_SENSOR_FAILURE_CHOICE (9u)
#define BEAMRIG_EMCY_DRIVE_FAULT_NON_FINITE_STATE_CHOICE (10u)
#define BEAMRIG_EMCY_DRIVE_FAULT_DRIVE_FAULT_CHOICE (11u)
#define BEAMRIG_EMCY_DRIVE_FAULT_ENABLE_REJECTED_CHOICE (12u)
#define BEAMRIG_EMCY_DRIVE_FAULT_INTERNAL_CHOICE (13u)
#define BEAMRIG_EMCY_DRIVE_FAULT_SYNC_TIMEOUT_CHOICE (14u)
#define BEAMRIG_EMCY_DRIVE_FAULT_DUPLICATE_NODE_CHOICE (15u)
#define BEAMRIG_EMCY_DRIVE_FAULT_PERIOD_MISMATCH_CHOICE (16u)
#define BEAMRIG_EMCY_DRIVE_FAULT_SECOND_MASTER_CHOICE (17u)
#define BEAMRIG_EMCY_DRIVE_FAULT_DRIVE_DISABLED_CHOICE (18u)

#define BEAMRIG_EMCY_DRIVE_SEVERITY_CLEARED_CHOICE (0u)
#define BEAMRIG_EMCY_DRIVE_SEVERITY_WARNING_CHOICE (1u)
#define BEAMRIG_EMCY_DRIVE_SEVERITY_FAULT_CHOICE (2u)

#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_NONE_CHOICE (0u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_COMMAND_TIMEOUT_CHOICE (1u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_COMMAND_OUT_OF_RANGE_CHOICE (2u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_EMERGENCY_STOP_CHOICE (3u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_HEARTBEAT_LOST_CHOICE (4u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_TRAVEL_LIMIT_CHOICE (5u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_OVERCURRENT_CHOICE (6u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_OVERTEMPERATURE_CHOICE (7u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_SENSOR_TIMEOUT_CHOICE (8u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_SENSOR_FAILURE_CHOICE (9u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_NON_FINITE_STATE_CHOICE (10u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_DRIVE_FAULT_CHOICE (11u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_ENABLE_REJECTED_CHOICE (12u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_INTERNAL_CHOICE (13u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_SYNC_TIMEOUT_CHOICE (14u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_DUPLICATE_NODE_CHOICE (15u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_PERIOD_MISMATCH_CHOICE (16u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_SECOND_MASTER_CHOICE (17u)
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_DRIVE_DISABLED_CHOICE (18u)

#define BEAMRIG_EMCY_TIP_SENSOR_SEVERITY_CLEARED_CHOICE (0u)
#define BEAMRIG_EMCY_TIP_SENSOR_SEVERITY_WARNING_CHOICE (1u)
#define BEAMRIG_EMCY_TIP_SENSOR_SEVERITY_FAULT_CHOICE (2u)

#define BEAMRIG_DRIVE_STATUS_STATE_DISABLED_CHOICE (0u)
#define BEAMRIG_DRIVE_STATUS_STATE_ENABLED_CHOICE (1u)
#define BEAMRIG_DRIVE_STATUS_STATE_FAULT_CHOICE (2u)

#define BEAMRIG_DRIVE_STATUS_FAULT_NONE_CHOICE (0u)
#define BEAMRIG_DRIVE_STATUS_FAULT_COMMAND_TIMEOUT_CHOICE (1u)
#define BEAMRIG_DRIVE_STATUS_FAULT_COMMAND_OUT_OF_RANGE_CHOICE (2u)
#define BEAMRIG_DRIVE_STATUS_FAULT_EMERGENCY_STOP_CHOICE (3u)
#define BEAMRIG_DRIVE_STATUS_FAULT_HEARTBEAT_LOST_CHOICE (4u)
#define BEAMRIG_DRIVE_STATUS_FAULT_TRAVEL_LIMIT_CHOICE (5u)
#define BEAMRIG_DRIVE_STATUS_FAULT_OVERCURRENT_CHOICE (6u)
#define BEAMRIG_DRIVE_STATUS_FAULT_OVERTEMPERATURE_CHOICE (7u)
#define BEAMRIG_DRIVE_STATUS_FAULT_SENSOR_TIMEOUT_CHOICE (8u)
#define BEAMRIG_DRIVE_STATUS_FAULT_SENSOR_FAILURE_CHOICE (9u)
#define BEAMRIG_DRIVE_STATUS_FAULT_NON_FINITE_STATE_CHOICE (10u)
#define BEAMRIG_DRIVE_STATUS_FAULT_DRIVE_FAULT_CHOICE (11u)
#define BEAMRIG_DRIVE_STATUS_FAULT_ENABLE_REJECTED_CHOICE (12u)
#define BEAMRIG_DRIVE_STATUS_FAULT_INTERNAL_CHOICE (13u)
#define BEAMRIG_DRIVE_STATUS_FAULT_SYNC_TIMEOUT_CHOICE (14u)
#define BEAMRIG_DRIVE_STATUS_FAULT_DUPLICATE_NODE_CHOICE (15u)
#define BEAMRIG_DRIVE_STATUS_FAULT_PERIOD_MISMATCH_CHOICE (16u)
#define BEAMRIG_DRIVE_STATUS_FAULT_SECOND_MASTER_CHOICE (17u)
#define BEAMRIG_DRIVE_STATUS_FAULT_DRIVE_DISABLED_CHOICE (18u)

#define BEAMRIG_DRIVE_CONTROL_REQUEST_ENABLE_CHOICE (1u)
#define BEAMRIG_DRIVE_CONTROL_REQUEST_DISABLE_CHOICE (2u)
#define BEAMRIG_DRIVE_CONTROL_REQUEST_CLEAR_FAULT_CHOICE (3u)

#define BEAMRIG_HEARTBEAT_CONTROLLER_STATE_BOOT_UP_CHOICE (0u)
#define BEAMRIG_HEARTBEAT_CONTROLLER_STATE_STOPPED_CHOICE (4u)
#define BEAMRIG_HEARTBEAT_CONTROLLER_STATE_OPERATIONAL_CHOICE (5u)
#define BEAMRIG_HEARTBEAT_CONTROLLER_STATE_PRE_OPERATIONAL_CHOICE (127u)

#define BEAMRIG_HEARTBEAT_DRIVE_STATE_BOOT_UP_CHOICE (0u)
#define BEAMRIG_HEARTBEAT_DRIVE_STATE_STOPPED_CHOICE (4u)
#define BEAMRIG_HEARTBEAT_DRIVE_STATE_OPERATIONAL_CHOICE (5u)
#define BEAMRIG_HEARTBEAT_DRIVE_STATE_PRE_OPERATIONAL_CHOICE (127u)

#define BEAMRIG_HEARTBEAT_TIP_SENSOR_STATE_BOOT_UP_CHOICE (0u)
#define BEAMRIG_HEARTBEAT_TIP_SENSOR_STATE_STOPPED_CHOICE (4u)
#define BEAMRIG_HEARTBEAT_TIP_SENSOR_STATE_OPERATIONAL_CHOICE (5u)
#define BEAMRIG_HEARTBEAT_TIP_SENSOR_STATE_PRE_OPERATIONAL_CHOICE (127u)

/* Frame Names. */
#define BEAMRIG_ESTOP_NAME "ESTOP"
#define BEAMRIG_SYNC_NAME "SYNC"
#define BEAMRIG_EMCY_CONTROLLER_NAME "EMCY_CONTROLLER"
#define BEAMRIG_EMCY_DRIVE_NAME "EMCY_DRIVE"
#define BEAMRIG_EMCY_TIP_SENSOR_NAME "EMCY_TIP_SENSOR"
#define BEAMRIG_TIP_SENSOR_NAME "TIP_SENSOR"
#define BEAMRIG_TIP_RATE_NAME "TIP_RATE"
#define BEAMRIG_BASE_ENCODER_NAME "BASE_ENCODER"
#define BEAMRIG_FORCE_COMMAND_NAME "FORCE_COMMAND"
#define BEAMRIG_DRIVE_STATUS_NAME "DRIVE_STATUS"
#define BEAMRIG_DRIVE_CONTROL_NAME "DRIVE_CONTROL"
#define BEAMRIG_HEARTBEAT_CONTROLLER_NAME "HEARTBEAT_CONTROLLER"
#define BEAMRIG_HEARTBEAT_DRIVE_NAME "HEARTBEAT_DRIVE"
#define BEAMRIG_HEARTBEAT_TIP_SENSOR_NAME "HEARTBEAT_TIP_SENSOR"

/* Signal Names. */
#define BEAMRIG_ESTOP_SOURCE_NAME "source"
#define BEAMRIG_ESTOP_REASON_NAME "reason"
#define BEAMRIG_SYNC_CYCLE_NAME "cycle"
#define BEAMRIG_SYNC_PERIOD_US_NAME "period_us"
#define BEAMRIG_EMCY_CONTROLLER_FAULT_NAME "fault"
#define BEAMRIG_EMCY_CONTROLLER_SEVERITY_NAME "severity"
#define BEAMRIG_EMCY_CONTROLLER_DETAIL_NAME "detail"
#define BEAMRIG_EMCY_CONTROLLER_CYCLE_NAME "cycle"
#define BEAMRIG_EMCY_DRIVE_FAULT_NAME "fault"
#define BEAMRIG_EMCY_DRIVE_SEVERITY_NAME "severity"
#define BEAMRIG_EMCY_DRIVE_DETAIL_NAME "detail"
#define BEAMRIG_EMCY_DRIVE_CYCLE_NAME "cycle"
#define BEAMRIG_EMCY_TIP_SENSOR_FAULT_NAME "fault"
#define BEAMRIG_EMCY_TIP_SENSOR_SEVERITY_NAME "severity"
#define BEAMRIG_EMCY_TIP_SENSOR_DETAIL_NAME "detail"
#define BEAMRIG_EMCY_TIP_SENSOR_CYCLE_NAME "cycle"
#define BEAMRIG_TIP_SENSOR_CRC_NAME "crc"
#define BEAMRIG_TIP_SENSOR_COUNTER_NAME "counter"
#define BEAMRIG_TIP_SENSOR_TIP_DISPLACEMENT_SATURATED_NAME "tip_displacement_saturated"
#define BEAMRIG_TIP_SENSOR_TIP_ROTATION_SATURATED_NAME "tip_rotation_saturated"
#define BEAMRIG_TIP_SENSOR_TIP_DISPLACEMENT_NAME "tip_displacement"
#define BEAMRIG_TIP_SENSOR_TIP_ROTATION_NAME "tip_rotation"
#define BEAMRIG_TIP_RATE_CRC_NAME "crc"
#define BEAMRIG_TIP_RATE_COUNTER_NAME "counter"
#define BEAMRIG_TIP_RATE_TIP_VELOCITY_SATURATED_NAME "tip_velocity_saturated"
#define BEAMRIG_TIP_RATE_TIP_VELOCITY_NAME "tip_velocity"
#define BEAMRIG_BASE_ENCODER_CRC_NAME "crc"
#define BEAMRIG_BASE_ENCODER_COUNTER_NAME "counter"
#define BEAMRIG_BASE_ENCODER_BASE_POSITION_SATURATED_NAME "base_position_saturated"
#define BEAMRIG_BASE_ENCODER_BASE_VELOCITY_SATURATED_NAME "base_velocity_saturated"
#define BEAMRIG_BASE_ENCODER_BASE_POSITION_NAME "base_position"
#define BEAMRIG_BASE_ENCODER_BASE_VELOCITY_NAME "base_velocity"
#define BEAMRIG_FORCE_COMMAND_CRC_NAME "crc"
#define BEAMRIG_FORCE_COMMAND_COUNTER_NAME "counter"
#define BEAMRIG_FORCE_COMMAND_FORCE_NAME "force"
#define BEAMRIG_FORCE_COMMAND_CYCLE_NAME "cycle"
#define BEAMRIG_DRIVE_STATUS_CRC_NAME "crc"
#define BEAMRIG_DRIVE_STATUS_COUNTER_NAME "counter"
#define BEAMRIG_DRIVE_STATUS_LIMITED_NAME "limited"
#define BEAMRIG_DRIVE_STATUS_ARMED_NAME "armed"
#define BEAMRIG_DRIVE_STATUS_STATE_NAME "state"
#define BEAMRIG_DRIVE_STATUS_FAULT_NAME "fault"
#define BEAMRIG_DRIVE_STATUS_APPLIED_FORCE_NAME "applied_force"
#define BEAMRIG_DRIVE_CONTROL_CRC_NAME "crc"
#define BEAMRIG_DRIVE_CONTROL_COUNTER_NAME "counter"
#define BEAMRIG_DRIVE_CONTROL_REQUEST_NAME "request"
#define BEAMRIG_HEARTBEAT_CONTROLLER_STATE_NAME "state"
#define BEAMRIG_HEARTBEAT_CONTROLLER_PROTOCOL_VERSION_NAME "protocol_version"
#define BEAMRIG_HEARTBEAT_CONTROLLER_COUNTER_NAME "counter"
#define BEAMRIG_HEARTBEAT_DRIVE_STATE_NAME "state"
#define BEAMRIG_HEARTBEAT_DRIVE_PROTOCOL_VERSION_NAME "protocol_version"
#define BEAMRIG_HEARTBEAT_DRIVE_COUNTER_NAME "counter"
#define BEAMRIG_HEARTBEAT_TIP_SENSOR_STATE_NAME "state"
#define BEAMRIG_HEARTBEAT_TIP_SENSOR_PROTOCOL_VERSION_NAME "protocol_version"
#define BEAMRIG_HEARTBEAT_TIP_SENSOR_COUNTER_NAME "counter"

/**
 * Signals in message ESTOP.
 *
 * Emergency stop. Acted on by ID alone: any DLC, any payload stops the drive.
 *
 * All signal values are as on the CAN bus.
 */
struct beamrig_estop_t {
    /**
     * node ID of the sender (out of range: reject)
     *
     * Range: 1..15 (1..15 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t source;

    /**
     * why the stop was asserted (out of range: reject)
     *
     * Range: 0..18 (0..18 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t reason;
};

/**
 * Signals in message SYNC.
 *
 * Starts a cycle: sensor and drive sample on its reception.
 *
 * All signal values are as on the CAN bus.
 */
struct beamrig_sync_t {
    /**
     * cycle counter, +1 per SYNC, wraps at 2^32
     *
     * Range: 0..4294967295 (0..4294967295 -)
     * Scale: 1
     * Offset: 0
     */
    uint32_t cycle;

    /**
     * cycle period T in microseconds (out of range: reject)
     *
     * Range: 1..65535 (1..65535 us)
     * Scale: 1
     * Offset: 0
     */
    uint16_t period_us;
};

/**
 * Signals in message EMCY_CONTROLLER.
 *
 * Error/EMCY: sent once when a fault is raised or cleared (not E2E protected: the sender has already acted).
 *
 * All signal values are as on the CAN bus.
 */
struct beamrig_emcy_controller_t {
    /**
     * fault code (out of range: reject)
     *
     * Range: 0..18 (0..18 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t fault;

    /**
     * raised, warning or cleared (out of range: reject)
     *
     * Range: 0..2 (0..2 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t severity;

    /**
     * fault-specific detail (out of range: reject)
     *
     * Range: 0..65535 (0..65535 -)
     * Scale: 1
     * Offset: 0
     */
    uint16_t detail;

    /**
     * SYNC cycle at which it happened
     *
     * Range: 0..4294967295 (0..4294967295 -)
     * Scale: 1
     * Offset: 0
     */
    uint32_t cycle;
};

/**
 * Signals in message EMCY_DRIVE.
 *
 * Error/EMCY: sent once when a fault is raised or cleared (not E2E protected: the sender has already acted).
 *
 * All signal values are as on the CAN bus.
 */
struct beamrig_emcy_drive_t {
    /**
     * fault code (out of range: reject)
     *
     * Range: 0..18 (0..18 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t fault;

    /**
     * raised, warning or cleared (out of range: reject)
     *
     * Range: 0..2 (0..2 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t severity;

    /**
     * fault-specific detail (out of range: reject)
     *
     * Range: 0..65535 (0..65535 -)
     * Scale: 1
     * Offset: 0
     */
    uint16_t detail;

    /**
     * SYNC cycle at which it happened
     *
     * Range: 0..4294967295 (0..4294967295 -)
     * Scale: 1
     * Offset: 0
     */
    uint32_t cycle;
};

/**
 * Signals in message EMCY_TIP_SENSOR.
 *
 * Error/EMCY: sent once when a fault is raised or cleared (not E2E protected: the sender has already acted).
 *
 * All signal values are as on the CAN bus.
 */
struct beamrig_emcy_tip_sensor_t {
    /**
     * fault code (out of range: reject)
     *
     * Range: 0..18 (0..18 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t fault;

    /**
     * raised, warning or cleared (out of range: reject)
     *
     * Range: 0..2 (0..2 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t severity;

    /**
     * fault-specific detail (out of range: reject)
     *
     * Range: 0..65535 (0..65535 -)
     * Scale: 1
     * Offset: 0
     */
    uint16_t detail;

    /**
     * SYNC cycle at which it happened
     *
     * Range: 0..4294967295 (0..4294967295 -)
     * Scale: 1
     * Offset: 0
     */
    uint32_t cycle;
};

/**
 * Signals in message TIP_SENSOR.
 *
 * Tip measurement sampled at SYNC reception.
 *
 * All signal values are as on the CAN bus.
 */
struct beamrig_tip_sensor_t {
    /**
     * E2E profile 2 CRC-8H2F, data IDs 0x10..0x1F (out of range: reject)
     *
     * Range: 0..255 (0..255 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t crc;

    /**
     * E2E alive counter (out of range: reject)
     *
     * Range: 0..15 (0..15 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t counter;

    /**
     * tip_displacement clamped at its range
     *
     * Range: 0..1 (0..1 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t tip_displacement_saturated;

    /**
     * tip_rotation clamped at its range
     *
     * Range: 0..1 (0..1 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t tip_rotation_saturated;

    /**
     * w(0): tip displacement (out of range: saturate)
     *
     * Range: -8000000..8000000 (-8..8 m)
     * Scale: 1e-06
     * Offset: 0
     */
    int32_t tip_displacement;

    /**
     * phi(0): tip cross-section rotation (out of range: saturate)
     *
     * Range: -1570796..1570796 (-1.5708..1.5708 rad)
     * Scale: 1e-06
     * Offset: 0
     */
    int32_t tip_rotation;
};

/**
 * Signals in message TIP_RATE.
 *
 * Optional: only sent by a sensor that measures tip velocity.
 *
 * All signal values are as on the CAN bus.
 */
struct beamrig_tip_rate_t {
    /**
     * E2E profile 2 CRC-8H2F, data IDs 0x20..0x2F (out of range: reject)
     *
     * Range: 0..255 (0..255 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t crc;

    /**
     * E2E alive counter (out of range: reject)
     *
     * Range: 0..15 (0..15 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t counter;

    /**
     * tip_velocity clamped at its range
     *
     * Range: 0..1 (0..1 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t tip_velocity_saturated;

    /**
     * w_t(0): tip velocity (out of range: saturate)
     *
     * Range: -8000000..8000000 (-8..8 m/s)
     * Scale: 1e-06
     * Offset: 0
     */
    int32_t tip_velocity;
};

/**
 * Signals in message BASE_ENCODER.
 *
 * Stage encoder sampled at SYNC reception.
 *
 * All signal values are as on the CAN bus.
 */
struct beamrig_base_encoder_t {
    /**
     * E2E profile 2 CRC-8H2F, data IDs 0x30..0x3F (out of range: reject)
     *
     * Range: 0..255 (0..255 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t crc;

    /**
     * E2E alive counter (out of range: reject)
     *
     * Range: 0..15 (0..15 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t counter;

    /**
     * base_position clamped at its range
     *
     * Range: 0..1 (0..1 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t base_position_saturated;

    /**
     * base_velocity clamped at its range
     *
     * Range: 0..1 (0..1 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t base_velocity_saturated;

    /**
     * W: stage position (out of range: saturate)
     *
     * Range: -8000000..8000000 (-8..8 m)
     * Scale: 1e-06
     * Offset: 0
     */
    int32_t base_position;

    /**
     * W_t: stage velocity (out of range: saturate)
     *
     * Range: -8000000..8000000 (-8..8 m/s)
     * Scale: 1e-06
     * Offset: 0
     */
    int32_t base_velocity;
};

/**
 * Signals in message FORCE_COMMAND.
 *
 * The only frame that feeds the drive's command watchdog.
 *
 * All signal values are as on the CAN bus.
 */
struct beamrig_force_command_t {
    /**
     * E2E profile 2 CRC-8H2F, data IDs 0x40..0x4F (out of range: reject)
     *
     * Range: 0..255 (0..255 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t crc;

    /**
     * E2E alive counter (out of range: reject)
     *
     * Range: 0..15 (0..15 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t counter;

    /**
     * U: commanded stage force (out of range: reject)
     *
     * Range: -10000000..10000000 (-10000..10000 N)
     * Scale: 0.001
     * Offset: 0
     */
    int32_t force;

    /**
     * low 16 bits of the SYNC cycle this command answers
     *
     * Range: 0..65535 (0..65535 -)
     * Scale: 1
     * Offset: 0
     */
    uint16_t cycle;
};

/**
 * Signals in message DRIVE_STATUS.
 *
 * Sent once per cycle after BASE_ENCODER.
 *
 * All signal values are as on the CAN bus.
 */
struct beamrig_drive_status_t {
    /**
     * E2E profile 2 CRC-8H2F, data IDs 0x50..0x5F (out of range: reject)
     *
     * Range: 0..255 (0..255 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t crc;

    /**
     * E2E alive counter (out of range: reject)
     *
     * Range: 0..15 (0..15 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t counter;

    /**
     * applied force clamped at the drive's own force limit
     *
     * Range: 0..1 (0..1 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t limited;

    /**
     * ARM_CYCLES zero commands seen: ENABLE would be accepted
     *
     * Range: 0..1 (0..1 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t armed;

    /**
     * drive state (out of range: reject)
     *
     * Range: 0..2 (0..2 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t state;

    /**
     * active fault (NONE unless state is FAULT) (out of range: reject)
     *
     * Range: 0..18 (0..18 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t fault;

    /**
     * force being applied when SYNC arrived (out of range: reject)
     *
     * Range: -10000000..10000000 (-10000..10000 N)
     * Scale: 0.001
     * Offset: 0
     */
    int32_t applied_force;
};

/**
 * Signals in message DRIVE_CONTROL.
 *
 * Sent on a state change, repeated each cycle until DRIVE_STATUS confirms.
 *
 * All signal values are as on the CAN bus.
 */
struct beamrig_drive_control_t {
    /**
     * E2E profile 2 CRC-8H2F, data IDs 0x60..0x6F (out of range: reject)
     *
     * Range: 0..255 (0..255 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t crc;

    /**
     * E2E alive counter (out of range: reject)
     *
     * Range: 0..15 (0..15 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t counter;

    /**
     * state change requested of the drive (out of range: reject)
     *
     * Range: 1..3 (1..3 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t request;
};

/**
 * Signals in message HEARTBEAT_CONTROLLER.
 *
 * Liveness every HEARTBEAT_PERIOD_S; consumers time out after HEARTBEAT_TIMEOUT_S.
 *
 * All signal values are as on the CAN bus.
 */
struct beamrig_heartbeat_controller_t {
    /**
     * node state (CANopen NMT numbering) (out of range: reject)
     *
     * Range: 0..127 (0..127 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t state;

    /**
     * PROTOCOL_VERSION the node speaks (out of range: reject)
     *
     * Range: 1..255 (1..255 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t protocol_version;

    /**
     * +1 per heartbeat, wraps at 256
     *
     * Range: 0..255 (0..255 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t counter;
};

/**
 * Signals in message HEARTBEAT_DRIVE.
 *
 * Liveness every HEARTBEAT_PERIOD_S; consumers time out after HEARTBEAT_TIMEOUT_S.
 *
 * All signal values are as on the CAN bus.
 */
struct beamrig_heartbeat_drive_t {
    /**
     * node state (CANopen NMT numbering) (out of range: reject)
     *
     * Range: 0..127 (0..127 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t state;

    /**
     * PROTOCOL_VERSION the node speaks (out of range: reject)
     *
     * Range: 1..255 (1..255 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t protocol_version;

    /**
     * +1 per heartbeat, wraps at 256
     *
     * Range: 0..255 (0..255 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t counter;
};

/**
 * Signals in message HEARTBEAT_TIP_SENSOR.
 *
 * Liveness every HEARTBEAT_PERIOD_S; consumers time out after HEARTBEAT_TIMEOUT_S.
 *
 * All signal values are as on the CAN bus.
 */
struct beamrig_heartbeat_tip_sensor_t {
    /**
     * node state (CANopen NMT numbering) (out of range: reject)
     *
     * Range: 0..127 (0..127 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t state;

    /**
     * PROTOCOL_VERSION the node speaks (out of range: reject)
     *
     * Range: 1..255 (1..255 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t protocol_version;

    /**
     * +1 per heartbeat, wraps at 256
     *
     * Range: 0..255 (0..255 -)
     * Scale: 1
     * Offset: 0
     */
    uint8_t counter;
};

/**
 * Pack message ESTOP.
 *
 * @param[out] dst_p Buffer to pack the message into.
 * @param[in] src_p Data to pack.
 * @param[in] size Size of dst_p.
 *
 * @return Size of packed data, or negative error code.
 */
int beamrig_estop_pack(
    uint8_t *dst_p,
    const struct beamrig_estop_t *src_p,
    size_t size);

/**
 * Unpack message ESTOP.
 *
 * @param[out] dst_p Object to unpack the message into.
 * @param[in] src_p Message to unpack.
 * @param[in] size Size of src_p.
 *
 * @return zero(0) or negative error code.
 */
int beamrig_estop_unpack(
    struct beamrig_estop_t *dst_p,
    const uint8_t *src_p,
    size_t size);

/**
 * Init message fields to default values from ESTOP.
 *
 * @param[in] msg_p Message to init.
 *
 * @return zero(0) on success or (-1) in case of nullptr argument.
 */
int beamrig_estop_init(struct beamrig_estop_t *msg_p);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_estop_source_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_estop_source_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_estop_source_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_estop_source_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_estop_reason_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_estop_reason_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_estop_reason_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_estop_reason_is_in_phys_range(double value);

/**
 * Pack message SYNC.
 *
 * @param[out] dst_p Buffer to pack the message into.
 * @param[in] src_p Data to pack.
 * @param[in] size Size of dst_p.
 *
 * @return Size of packed data, or negative error code.
 */
int beamrig_sync_pack(
    uint8_t *dst_p,
    const struct beamrig_sync_t *src_p,
    size_t size);

/**
 * Unpack message SYNC.
 *
 * @param[out] dst_p Object to unpack the message into.
 * @param[in] src_p Message to unpack.
 * @param[in] size Size of src_p.
 *
 * @return zero(0) or negative error code.
 */
int beamrig_sync_unpack(
    struct beamrig_sync_t *dst_p,
    const uint8_t *src_p,
    size_t size);

/**
 * Init message fields to default values from SYNC.
 *
 * @param[in] msg_p Message to init.
 *
 * @return zero(0) on success or (-1) in case of nullptr argument.
 */
int beamrig_sync_init(struct beamrig_sync_t *msg_p);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint32_t beamrig_sync_cycle_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_sync_cycle_decode(uint32_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_sync_cycle_is_in_range(uint32_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_sync_cycle_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint16_t beamrig_sync_period_us_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_sync_period_us_decode(uint16_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_sync_period_us_is_in_range(uint16_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_sync_period_us_is_in_phys_range(double value);

/**
 * Pack message EMCY_CONTROLLER.
 *
 * @param[out] dst_p Buffer to pack the message into.
 * @param[in] src_p Data to pack.
 * @param[in] size Size of dst_p.
 *
 * @return Size of packed data, or negative error code.
 */
int beamrig_emcy_controller_pack(
    uint8_t *dst_p,
    const struct beamrig_emcy_controller_t *src_p,
    size_t size);

/**
 * Unpack message EMCY_CONTROLLER.
 *
 * @param[out] dst_p Object to unpack the message into.
 * @param[in] src_p Message to unpack.
 * @param[in] size Size of src_p.
 *
 * @return zero(0) or negative error code.
 */
int beamrig_emcy_controller_unpack(
    struct beamrig_emcy_controller_t *dst_p,
    const uint8_t *src_p,
    size_t size);

/**
 * Init message fields to default values from EMCY_CONTROLLER.
 *
 * @param[in] msg_p Message to init.
 *
 * @return zero(0) on success or (-1) in case of nullptr argument.
 */
int beamrig_emcy_controller_init(struct beamrig_emcy_controller_t *msg_p);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_emcy_controller_fault_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_emcy_controller_fault_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_controller_fault_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_controller_fault_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_emcy_controller_severity_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_emcy_controller_severity_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_controller_severity_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_controller_severity_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint16_t beamrig_emcy_controller_detail_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_emcy_controller_detail_decode(uint16_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_controller_detail_is_in_range(uint16_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_controller_detail_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint32_t beamrig_emcy_controller_cycle_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_emcy_controller_cycle_decode(uint32_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_controller_cycle_is_in_range(uint32_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_controller_cycle_is_in_phys_range(double value);

/**
 * Pack message EMCY_DRIVE.
 *
 * @param[out] dst_p Buffer to pack the message into.
 * @param[in] src_p Data to pack.
 * @param[in] size Size of dst_p.
 *
 * @return Size of packed data, or negative error code.
 */
int beamrig_emcy_drive_pack(
    uint8_t *dst_p,
    const struct beamrig_emcy_drive_t *src_p,
    size_t size);

/**
 * Unpack message EMCY_DRIVE.
 *
 * @param[out] dst_p Object to unpack the message into.
 * @param[in] src_p Message to unpack.
 * @param[in] size Size of src_p.
 *
 * @return zero(0) or negative error code.
 */
int beamrig_emcy_drive_unpack(
    struct beamrig_emcy_drive_t *dst_p,
    const uint8_t *src_p,
    size_t size);

/**
 * Init message fields to default values from EMCY_DRIVE.
 *
 * @param[in] msg_p Message to init.
 *
 * @return zero(0) on success or (-1) in case of nullptr argument.
 */
int beamrig_emcy_drive_init(struct beamrig_emcy_drive_t *msg_p);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_emcy_drive_fault_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_emcy_drive_fault_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_drive_fault_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_drive_fault_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_emcy_drive_severity_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_emcy_drive_severity_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_drive_severity_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_drive_severity_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint16_t beamrig_emcy_drive_detail_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_emcy_drive_detail_decode(uint16_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_drive_detail_is_in_range(uint16_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_drive_detail_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint32_t beamrig_emcy_drive_cycle_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_emcy_drive_cycle_decode(uint32_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_drive_cycle_is_in_range(uint32_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_drive_cycle_is_in_phys_range(double value);

/**
 * Pack message EMCY_TIP_SENSOR.
 *
 * @param[out] dst_p Buffer to pack the message into.
 * @param[in] src_p Data to pack.
 * @param[in] size Size of dst_p.
 *
 * @return Size of packed data, or negative error code.
 */
int beamrig_emcy_tip_sensor_pack(
    uint8_t *dst_p,
    const struct beamrig_emcy_tip_sensor_t *src_p,
    size_t size);

/**
 * Unpack message EMCY_TIP_SENSOR.
 *
 * @param[out] dst_p Object to unpack the message into.
 * @param[in] src_p Message to unpack.
 * @param[in] size Size of src_p.
 *
 * @return zero(0) or negative error code.
 */
int beamrig_emcy_tip_sensor_unpack(
    struct beamrig_emcy_tip_sensor_t *dst_p,
    const uint8_t *src_p,
    size_t size);

/**
 * Init message fields to default values from EMCY_TIP_SENSOR.
 *
 * @param[in] msg_p Message to init.
 *
 * @return zero(0) on success or (-1) in case of nullptr argument.
 */
int beamrig_emcy_tip_sensor_init(struct beamrig_emcy_tip_sensor_t *msg_p);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_emcy_tip_sensor_fault_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_emcy_tip_sensor_fault_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_tip_sensor_fault_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_tip_sensor_fault_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_emcy_tip_sensor_severity_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_emcy_tip_sensor_severity_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_tip_sensor_severity_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_tip_sensor_severity_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint16_t beamrig_emcy_tip_sensor_detail_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_emcy_tip_sensor_detail_decode(uint16_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_tip_sensor_detail_is_in_range(uint16_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_tip_sensor_detail_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint32_t beamrig_emcy_tip_sensor_cycle_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_emcy_tip_sensor_cycle_decode(uint32_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_tip_sensor_cycle_is_in_range(uint32_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_emcy_tip_sensor_cycle_is_in_phys_range(double value);

/**
 * Pack message TIP_SENSOR.
 *
 * @param[out] dst_p Buffer to pack the message into.
 * @param[in] src_p Data to pack.
 * @param[in] size Size of dst_p.
 *
 * @return Size of packed data, or negative error code.
 */
int beamrig_tip_sensor_pack(
    uint8_t *dst_p,
    const struct beamrig_tip_sensor_t *src_p,
    size_t size);

/**
 * Unpack message TIP_SENSOR.
 *
 * @param[out] dst_p Object to unpack the message into.
 * @param[in] src_p Message to unpack.
 * @param[in] size Size of src_p.
 *
 * @return zero(0) or negative error code.
 */
int beamrig_tip_sensor_unpack(
    struct beamrig_tip_sensor_t *dst_p,
    const uint8_t *src_p,
    size_t size);

/**
 * Init message fields to default values from TIP_SENSOR.
 *
 * @param[in] msg_p Message to init.
 *
 * @return zero(0) on success or (-1) in case of nullptr argument.
 */
int beamrig_tip_sensor_init(struct beamrig_tip_sensor_t *msg_p);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_tip_sensor_crc_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_tip_sensor_crc_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_sensor_crc_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_sensor_crc_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_tip_sensor_counter_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_tip_sensor_counter_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_sensor_counter_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_sensor_counter_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_tip_sensor_tip_displacement_saturated_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_tip_sensor_tip_displacement_saturated_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_sensor_tip_displacement_saturated_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_sensor_tip_displacement_saturated_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_tip_sensor_tip_rotation_saturated_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_tip_sensor_tip_rotation_saturated_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_sensor_tip_rotation_saturated_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_sensor_tip_rotation_saturated_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
int32_t beamrig_tip_sensor_tip_displacement_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_tip_sensor_tip_displacement_decode(int32_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_sensor_tip_displacement_is_in_range(int32_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_sensor_tip_displacement_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
int32_t beamrig_tip_sensor_tip_rotation_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_tip_sensor_tip_rotation_decode(int32_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_sensor_tip_rotation_is_in_range(int32_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_sensor_tip_rotation_is_in_phys_range(double value);

/**
 * Pack message TIP_RATE.
 *
 * @param[out] dst_p Buffer to pack the message into.
 * @param[in] src_p Data to pack.
 * @param[in] size Size of dst_p.
 *
 * @return Size of packed data, or negative error code.
 */
int beamrig_tip_rate_pack(
    uint8_t *dst_p,
    const struct beamrig_tip_rate_t *src_p,
    size_t size);

/**
 * Unpack message TIP_RATE.
 *
 * @param[out] dst_p Object to unpack the message into.
 * @param[in] src_p Message to unpack.
 * @param[in] size Size of src_p.
 *
 * @return zero(0) or negative error code.
 */
int beamrig_tip_rate_unpack(
    struct beamrig_tip_rate_t *dst_p,
    const uint8_t *src_p,
    size_t size);

/**
 * Init message fields to default values from TIP_RATE.
 *
 * @param[in] msg_p Message to init.
 *
 * @return zero(0) on success or (-1) in case of nullptr argument.
 */
int beamrig_tip_rate_init(struct beamrig_tip_rate_t *msg_p);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_tip_rate_crc_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_tip_rate_crc_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_rate_crc_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_rate_crc_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_tip_rate_counter_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_tip_rate_counter_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_rate_counter_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_rate_counter_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_tip_rate_tip_velocity_saturated_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_tip_rate_tip_velocity_saturated_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_rate_tip_velocity_saturated_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_rate_tip_velocity_saturated_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
int32_t beamrig_tip_rate_tip_velocity_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_tip_rate_tip_velocity_decode(int32_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_rate_tip_velocity_is_in_range(int32_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_tip_rate_tip_velocity_is_in_phys_range(double value);

/**
 * Pack message BASE_ENCODER.
 *
 * @param[out] dst_p Buffer to pack the message into.
 * @param[in] src_p Data to pack.
 * @param[in] size Size of dst_p.
 *
 * @return Size of packed data, or negative error code.
 */
int beamrig_base_encoder_pack(
    uint8_t *dst_p,
    const struct beamrig_base_encoder_t *src_p,
    size_t size);

/**
 * Unpack message BASE_ENCODER.
 *
 * @param[out] dst_p Object to unpack the message into.
 * @param[in] src_p Message to unpack.
 * @param[in] size Size of src_p.
 *
 * @return zero(0) or negative error code.
 */
int beamrig_base_encoder_unpack(
    struct beamrig_base_encoder_t *dst_p,
    const uint8_t *src_p,
    size_t size);

/**
 * Init message fields to default values from BASE_ENCODER.
 *
 * @param[in] msg_p Message to init.
 *
 * @return zero(0) on success or (-1) in case of nullptr argument.
 */
int beamrig_base_encoder_init(struct beamrig_base_encoder_t *msg_p);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_base_encoder_crc_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_base_encoder_crc_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_base_encoder_crc_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_base_encoder_crc_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_base_encoder_counter_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_base_encoder_counter_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_base_encoder_counter_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_base_encoder_counter_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_base_encoder_base_position_saturated_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_base_encoder_base_position_saturated_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_base_encoder_base_position_saturated_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_base_encoder_base_position_saturated_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_base_encoder_base_velocity_saturated_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_base_encoder_base_velocity_saturated_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_base_encoder_base_velocity_saturated_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_base_encoder_base_velocity_saturated_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
int32_t beamrig_base_encoder_base_position_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_base_encoder_base_position_decode(int32_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_base_encoder_base_position_is_in_range(int32_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_base_encoder_base_position_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
int32_t beamrig_base_encoder_base_velocity_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_base_encoder_base_velocity_decode(int32_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_base_encoder_base_velocity_is_in_range(int32_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_base_encoder_base_velocity_is_in_phys_range(double value);

/**
 * Pack message FORCE_COMMAND.
 *
 * @param[out] dst_p Buffer to pack the message into.
 * @param[in] src_p Data to pack.
 * @param[in] size Size of dst_p.
 *
 * @return Size of packed data, or negative error code.
 */
int beamrig_force_command_pack(
    uint8_t *dst_p,
    const struct beamrig_force_command_t *src_p,
    size_t size);

/**
 * Unpack message FORCE_COMMAND.
 *
 * @param[out] dst_p Object to unpack the message into.
 * @param[in] src_p Message to unpack.
 * @param[in] size Size of src_p.
 *
 * @return zero(0) or negative error code.
 */
int beamrig_force_command_unpack(
    struct beamrig_force_command_t *dst_p,
    const uint8_t *src_p,
    size_t size);

/**
 * Init message fields to default values from FORCE_COMMAND.
 *
 * @param[in] msg_p Message to init.
 *
 * @return zero(0) on success or (-1) in case of nullptr argument.
 */
int beamrig_force_command_init(struct beamrig_force_command_t *msg_p);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_force_command_crc_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_force_command_crc_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_force_command_crc_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_force_command_crc_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_force_command_counter_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_force_command_counter_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_force_command_counter_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_force_command_counter_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
int32_t beamrig_force_command_force_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_force_command_force_decode(int32_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_force_command_force_is_in_range(int32_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_force_command_force_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint16_t beamrig_force_command_cycle_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_force_command_cycle_decode(uint16_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_force_command_cycle_is_in_range(uint16_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_force_command_cycle_is_in_phys_range(double value);

/**
 * Pack message DRIVE_STATUS.
 *
 * @param[out] dst_p Buffer to pack the message into.
 * @param[in] src_p Data to pack.
 * @param[in] size Size of dst_p.
 *
 * @return Size of packed data, or negative error code.
 */
int beamrig_drive_status_pack(
    uint8_t *dst_p,
    const struct beamrig_drive_status_t *src_p,
    size_t size);

/**
 * Unpack message DRIVE_STATUS.
 *
 * @param[out] dst_p Object to unpack the message into.
 * @param[in] src_p Message to unpack.
 * @param[in] size Size of src_p.
 *
 * @return zero(0) or negative error code.
 */
int beamrig_drive_status_unpack(
    struct beamrig_drive_status_t *dst_p,
    const uint8_t *src_p,
    size_t size);

/**
 * Init message fields to default values from DRIVE_STATUS.
 *
 * @param[in] msg_p Message to init.
 *
 * @return zero(0) on success or (-1) in case of nullptr argument.
 */
int beamrig_drive_status_init(struct beamrig_drive_status_t *msg_p);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_drive_status_crc_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_drive_status_crc_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_status_crc_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_status_crc_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_drive_status_counter_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_drive_status_counter_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_status_counter_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_status_counter_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_drive_status_limited_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_drive_status_limited_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_status_limited_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_status_limited_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_drive_status_armed_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_drive_status_armed_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_status_armed_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_status_armed_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_drive_status_state_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_drive_status_state_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_status_state_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_status_state_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_drive_status_fault_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_drive_status_fault_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_status_fault_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_status_fault_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
int32_t beamrig_drive_status_applied_force_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_drive_status_applied_force_decode(int32_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_status_applied_force_is_in_range(int32_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_status_applied_force_is_in_phys_range(double value);

/**
 * Pack message DRIVE_CONTROL.
 *
 * @param[out] dst_p Buffer to pack the message into.
 * @param[in] src_p Data to pack.
 * @param[in] size Size of dst_p.
 *
 * @return Size of packed data, or negative error code.
 */
int beamrig_drive_control_pack(
    uint8_t *dst_p,
    const struct beamrig_drive_control_t *src_p,
    size_t size);

/**
 * Unpack message DRIVE_CONTROL.
 *
 * @param[out] dst_p Object to unpack the message into.
 * @param[in] src_p Message to unpack.
 * @param[in] size Size of src_p.
 *
 * @return zero(0) or negative error code.
 */
int beamrig_drive_control_unpack(
    struct beamrig_drive_control_t *dst_p,
    const uint8_t *src_p,
    size_t size);

/**
 * Init message fields to default values from DRIVE_CONTROL.
 *
 * @param[in] msg_p Message to init.
 *
 * @return zero(0) on success or (-1) in case of nullptr argument.
 */
int beamrig_drive_control_init(struct beamrig_drive_control_t *msg_p);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_drive_control_crc_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_drive_control_crc_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_control_crc_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_control_crc_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_drive_control_counter_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_drive_control_counter_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_control_counter_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_control_counter_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_drive_control_request_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_drive_control_request_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_control_request_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_drive_control_request_is_in_phys_range(double value);

/**
 * Pack message HEARTBEAT_CONTROLLER.
 *
 * @param[out] dst_p Buffer to pack the message into.
 * @param[in] src_p Data to pack.
 * @param[in] size Size of dst_p.
 *
 * @return Size of packed data, or negative error code.
 */
int beamrig_heartbeat_controller_pack(
    uint8_t *dst_p,
    const struct beamrig_heartbeat_controller_t *src_p,
    size_t size);

/**
 * Unpack message HEARTBEAT_CONTROLLER.
 *
 * @param[out] dst_p Object to unpack the message into.
 * @param[in] src_p Message to unpack.
 * @param[in] size Size of src_p.
 *
 * @return zero(0) or negative error code.
 */
int beamrig_heartbeat_controller_unpack(
    struct beamrig_heartbeat_controller_t *dst_p,
    const uint8_t *src_p,
    size_t size);

/**
 * Init message fields to default values from HEARTBEAT_CONTROLLER.
 *
 * @param[in] msg_p Message to init.
 *
 * @return zero(0) on success or (-1) in case of nullptr argument.
 */
int beamrig_heartbeat_controller_init(struct beamrig_heartbeat_controller_t *msg_p);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_heartbeat_controller_state_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_heartbeat_controller_state_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_controller_state_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_controller_state_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_heartbeat_controller_protocol_version_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_heartbeat_controller_protocol_version_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_controller_protocol_version_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_controller_protocol_version_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_heartbeat_controller_counter_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_heartbeat_controller_counter_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_controller_counter_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_controller_counter_is_in_phys_range(double value);

/**
 * Pack message HEARTBEAT_DRIVE.
 *
 * @param[out] dst_p Buffer to pack the message into.
 * @param[in] src_p Data to pack.
 * @param[in] size Size of dst_p.
 *
 * @return Size of packed data, or negative error code.
 */
int beamrig_heartbeat_drive_pack(
    uint8_t *dst_p,
    const struct beamrig_heartbeat_drive_t *src_p,
    size_t size);

/**
 * Unpack message HEARTBEAT_DRIVE.
 *
 * @param[out] dst_p Object to unpack the message into.
 * @param[in] src_p Message to unpack.
 * @param[in] size Size of src_p.
 *
 * @return zero(0) or negative error code.
 */
int beamrig_heartbeat_drive_unpack(
    struct beamrig_heartbeat_drive_t *dst_p,
    const uint8_t *src_p,
    size_t size);

/**
 * Init message fields to default values from HEARTBEAT_DRIVE.
 *
 * @param[in] msg_p Message to init.
 *
 * @return zero(0) on success or (-1) in case of nullptr argument.
 */
int beamrig_heartbeat_drive_init(struct beamrig_heartbeat_drive_t *msg_p);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_heartbeat_drive_state_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_heartbeat_drive_state_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_drive_state_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_drive_state_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_heartbeat_drive_protocol_version_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_heartbeat_drive_protocol_version_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_drive_protocol_version_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_drive_protocol_version_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_heartbeat_drive_counter_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_heartbeat_drive_counter_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_drive_counter_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_drive_counter_is_in_phys_range(double value);

/**
 * Pack message HEARTBEAT_TIP_SENSOR.
 *
 * @param[out] dst_p Buffer to pack the message into.
 * @param[in] src_p Data to pack.
 * @param[in] size Size of dst_p.
 *
 * @return Size of packed data, or negative error code.
 */
int beamrig_heartbeat_tip_sensor_pack(
    uint8_t *dst_p,
    const struct beamrig_heartbeat_tip_sensor_t *src_p,
    size_t size);

/**
 * Unpack message HEARTBEAT_TIP_SENSOR.
 *
 * @param[out] dst_p Object to unpack the message into.
 * @param[in] src_p Message to unpack.
 * @param[in] size Size of src_p.
 *
 * @return zero(0) or negative error code.
 */
int beamrig_heartbeat_tip_sensor_unpack(
    struct beamrig_heartbeat_tip_sensor_t *dst_p,
    const uint8_t *src_p,
    size_t size);

/**
 * Init message fields to default values from HEARTBEAT_TIP_SENSOR.
 *
 * @param[in] msg_p Message to init.
 *
 * @return zero(0) on success or (-1) in case of nullptr argument.
 */
int beamrig_heartbeat_tip_sensor_init(struct beamrig_heartbeat_tip_sensor_t *msg_p);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_heartbeat_tip_sensor_state_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_heartbeat_tip_sensor_state_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_tip_sensor_state_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_tip_sensor_state_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_heartbeat_tip_sensor_protocol_version_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_heartbeat_tip_sensor_protocol_version_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_tip_sensor_protocol_version_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_tip_sensor_protocol_version_is_in_phys_range(double value);

/**
 * Encode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to encode.
 *
 * @return Encoded signal.
 */
uint8_t beamrig_heartbeat_tip_sensor_counter_encode(double value);

/**
 * Decode given signal by applying scaling and offset.
 *
 * @param[in] value Signal to decode.
 *
 * @return Decoded signal.
 */
double beamrig_heartbeat_tip_sensor_counter_decode(uint8_t value);

/**
 * Check that given signal is in allowed range.
 *
 * @param[in] value Signal to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_tip_sensor_counter_is_in_range(uint8_t value);

/**
 * Check that given physical value is in allowed range before encoding.
 *
 * Use this BEFORE calling _encode() to avoid silent integer overflow:
 *   encode(-1.0) on a [0,100] signal wraps to 255 and passes is_in_range().
 *   is_in_phys_range(-1.0) correctly returns false.
 *
 * @param[in] value Physical signal value to check.
 *
 * @return true if in range, false otherwise.
 */
bool beamrig_heartbeat_tip_sensor_counter_is_in_phys_range(double value);


#ifdef __cplusplus
}
#endif

#endif
