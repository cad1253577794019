/*
 * beamrig's CiA 402 test drive: the application on top of CANopenNode (CO_application.h hooks).
 *
 * - the CiA 402 state machine driven by 0x6040 (an RPDO applied at SYNC, or an SDO write),
 *   statusword 0x6041 as beamrig's simulated drive reports it (src/beamrig/cia402/state.py);
 * - cyclic synchronous torque only (0x6060 accepts 0 and 10): 0x6071 per mille of 0x6076,
 *   limited to +-0x6072, applied in OPERATION ENABLED; 0x6077 reports what is applied;
 * - a carriage M*W'' = F - c*W' (exact for a force held constant between updates), W and W'
 *   in 0x6064 / 0x606C; a rotary motor on a screw turns its torque into F = T*2*pi*gear/lead.
 *   The carriage steps one 0x1006 period at each SYNC (the drive's cycle is the bus's, as a
 *   CST drive interpolates on SYNC), so a controller that runs slower than real time on a
 *   loaded host still sees the dynamics of its nominal rate; without SYNC for 0.5 s (and
 *   two periods: the master gone) it moves on the clock;
 * - supervision and the 0x6007 reaction (0 none, 1 fault, 2 disable voltage, 3 quick stop):
 *   the RPDO deadline of 0x1400 sub 5 (event timer, ms: RPDO1 silent that long while
 *   OPERATIONAL, checked here against the clock -- CANopenNode checks a synchronous RPDO's
 *   timer only in cycles that saw a SYNC, so without SYNC it never fires) and CANopenNode's
 *   heartbeat consumer (0x1016); CANopenNode sends their EMCY (0x8250, 0x8130) itself;
 * - local faults with EMCY: the travel limit (0x7300) and an injected over-temperature on
 *   SIGUSR1 (0x4310), both through the fault reaction (0x605E: 0 torque off at once, else
 *   braking to standstill) into FAULT; a fault reset (rising bit 7) clears them;
 * - SIGUSR2 silences the heartbeat producer (0x1017 = 0, through CANopenNode's own write):
 *   a drive whose heartbeat is lost while its PDOs still flow;
 * - quick stop: braking to standstill, then SWITCH ON DISABLED (0x605A 0..4) or staying in
 *   QUICK STOP ACTIVE (5..8).
 * SYNC loss is CANopenNode's own EMCY 0x8100 (1.5 x 0x1006) and no 402 reaction: the RPDO
 * deadline and the heartbeat are what the master configures.
 *
 * Every state change and supervision event is one line of the event log (--log), with the
 * CLOCK_MONOTONIC time and the time since the last RPDO1 received, e.g.
 *   12.345678 STATE OPERATION_ENABLED -> FAULT_REACTION_ACTIVE cause=rpdo_deadline since_rpdo_ms=5.21
 */
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "CO_application.h"
#include "OD.h"
#include "drive.h"

typedef enum {
    NOT_READY_TO_SWITCH_ON,
    SWITCH_ON_DISABLED,
    READY_TO_SWITCH_ON,
    SWITCHED_ON,
    OPERATION_ENABLED,
    QUICK_STOP_ACTIVE,
    FAULT_REACTION_ACTIVE,
    FAULT
} state_t;

static const char* const STATE_NAMES[] = {"NOT_READY_TO_SWITCH_ON", "SWITCH_ON_DISABLED", "READY_TO_SWITCH_ON",
                                          "SWITCHED_ON", "OPERATION_ENABLED", "QUICK_STOP_ACTIVE",
                                          "FAULT_REACTION_ACTIVE", "FAULT"};
/* 0x6041 per state: CiA 402 state bits, voltage enabled (4) where powered, remote (9) always,
 * target torque followed (12) in OPERATION ENABLED -- as src/beamrig/cia402/state.py */
static const uint16_t STATUSWORD[] = {0x0200, 0x0240, 0x0231, 0x0233, 0x1237, 0x0217, 0x021F, 0x0208};
#define SW_INTERNAL_LIMIT 0x0800u

#define EMC_TRAVEL           0x7300u /* sensor: the stage's travel limit */
#define EMC_OVER_TEMPERATURE 0x4310u /* drive temperature (injected: SIGUSR1) */
#define EM_BIT_TRAVEL        (CO_EM_MANUFACTURER_START + 0U)
#define EM_BIT_TEMPERATURE   (CO_EM_MANUFACTURER_START + 1U)
#define BRAKE_TIME_S         0.02   /* braking force M*v/BRAKE_TIME_S, within 0x6072 */
#define STANDSTILL_MPS       1.0e-3 /* a stop is done below this speed ... */
#define STOP_TIMEOUT_S       1.0    /* ... or after this long */
#define PI                   3.14159265358979323846

static struct {
    state_t state;
    uint16_t last_cw;
    double x_m, v_mps, force_n, t_model; /* the carriage and the force applied since t_model */
    double t_last_sync;           /* SYNC received (CLOCK_MONOTONIC s) */
    unsigned long syncs;
    int16_t applied_permille;
    int limited;
    double stop_started;          /* QUICK STOP / FAULT REACTION: braking since */
    double t_last_rpdo;           /* RPDO1 received (CLOCK_MONOTONIC s; 0: none while OPERATIONAL) */
    unsigned long rpdos;
    int rpdo_timed_out, hb_lost;  /* supervision flags (edges trigger the 0x6007 reaction) */
    CO_NMT_internalState_t nmt;   /* the NMT state at the last supervision (its edges too) */
    int started;
    FILE* log;
    CO_t* co;
} d;

static void update_outputs(void);
static volatile sig_atomic_t inject_over_temperature = 0;
static volatile sig_atomic_t silence_heartbeat = 0;

static double
now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static void
event(const char* format, ...) {
    double t = now_s();
    FILE* out = d.log != NULL ? d.log : stderr;
    fprintf(out, "%.6f ", t);
    va_list ap;
    va_start(ap, format);
    vfprintf(out, format, ap);
    va_end(ap);
    if (d.t_last_rpdo > 0.0) {
        fprintf(out, " since_rpdo_ms=%.3f", (t - d.t_last_rpdo) * 1e3);
    }
    fputc('\n', out);
    fflush(out);
}

static void
set_state(state_t next, const char* cause) {
    if (next != d.state) {
        event("STATE %s -> %s cause=%s", STATE_NAMES[d.state], STATE_NAMES[next], cause);
        d.state = next;
        if (next == QUICK_STOP_ACTIVE || next == FAULT_REACTION_ACTIVE) {
            d.stop_started = now_s();
        }
    }
}

/* ------------------------------------------------------------------ carriage and force */

/* newtons per per-mille of 0x6071 */
static double
newton_per_permille(void) {
    double rated = (double)OD_DRIVE.x6076_motorRatedTorque * 1e-3; /* N or Nm */
    double per_permille = rated * 1e-3;
    if (drive_options.rotary) {
        return per_permille * 2.0 * PI * drive_options.gear_ratio / drive_options.feed_m_per_rev;
    }
    return per_permille;
}

/* The carriage over dt seconds with the force held. */
static void
step_model(double dt) {
    if (dt <= 0.0) {
        return;
    }
    double m = drive_options.mass_kg, c = drive_options.damping_ns_per_m, f = d.force_n, v0 = d.v_mps;
    if (c > 0.0) {
        double v_inf = f / c, decay = exp(-c * dt / m);
        d.x_m += v_inf * dt + (v0 - v_inf) * (m / c) * (1.0 - decay);
        d.v_mps = v_inf + (v0 - v_inf) * decay;
    } else {
        d.x_m += v0 * dt + 0.5 * f / m * dt * dt;
        d.v_mps = v0 + f / m * dt;
    }
}

static double
sync_period_s(void) {
    return (double)OD_PERSIST_COMM.x1006_communicationCyclePeriod * 1e-6;
}

/* SYNCs further apart than this (and two periods) do not pace the carriage: the master is gone */
#define PACE_TIMEOUT_S 0.5

static int
paced_at(double t) {
    double period = sync_period_s(), limit = 2.0 * period > PACE_TIMEOUT_S ? 2.0 * period : PACE_TIMEOUT_S;
    return period > 0.0 && d.t_last_sync > 0.0 && t - d.t_last_sync <= limit;
}

/* On the clock, only while no SYNC paces the carriage (none yet, or none for PACE_TIMEOUT_S). */
static void
advance_model(double t) {
    int paced = paced_at(t);
    if (!paced) {
        step_model(t - d.t_model);
    }
    d.t_model = t;
}

/* SYNC received (RT thread, before the RPDO it latches is applied and the TPDOs are built):
 * one period with the force of the last cycle, then the actual values of the TPDOs. */
static void
sync_received(void* object) {
    (void)object;
    double t = now_s(), period = sync_period_s();
    CO_LOCK_OD(d.co->CANmodule);
    if (period > 0.0 && paced_at(t)) {
        step_model(period); /* one cycle of the bus, however late the SYNC */
        d.t_model = t;
    } else {
        advance_model(t);
    }
    d.t_last_sync = t;
    d.syncs++;
    update_outputs();
    CO_UNLOCK_OD(d.co->CANmodule);
}

static int32_t
saturate_i32(double value) {
    return value >= 2147483647.0 ? 2147483647 : value <= -2147483648.0 ? INT32_MIN : (int32_t)lround(value);
}

/* The force from now on, and every actual value the next TPDO carries. */
static void
update_outputs(void) {
    advance_model(now_s());
    double per = newton_per_permille();
    int limit = OD_DRIVE.x6072_maxTorque;
    d.limited = 0;
    if (d.state == OPERATION_ENABLED) {
        int target = OD_DRIVE.x6071_targetTorque;
        d.limited = target > limit || target < -limit;
        d.applied_permille = (int16_t)(target > limit ? limit : target < -limit ? -limit : target);
        d.force_n = d.applied_permille * per;
    } else if ((d.state == QUICK_STOP_ACTIVE || d.state == FAULT_REACTION_ACTIVE) && d.stop_started > 0.0
               && !(d.state == FAULT_REACTION_ACTIVE && OD_DRIVE.x605E_faultReactionOptionCode == 0)) {
        double brake = -drive_options.mass_kg * d.v_mps / BRAKE_TIME_S; /* to standstill */
        double permille = per > 0.0 ? brake / per : 0.0;
        permille = permille > limit ? limit : permille < -limit ? -limit : permille;
        d.applied_permille = (int16_t)lround(permille);
        d.force_n = d.applied_permille * per;
    } else {
        d.applied_permille = 0;
        d.force_n = 0.0;
    }
    OD_DRIVE.x6077_torqueActualValue = d.applied_permille;
    OD_DRIVE.x6041_statusword = STATUSWORD[d.state] | (d.limited ? SW_INTERNAL_LIMIT : 0u);
    OD_DRIVE.x6064_positionActualValue = saturate_i32(d.x_m * drive_options.counts_per_m);
    OD_DRIVE.x606C_velocityActualValue = saturate_i32(d.v_mps * drive_options.velocity_units_per_mps);
    OD_DRIVE.x6061_modesOfOperationDisplay = OD_DRIVE.x6060_modesOfOperation;
}

/* ------------------------------------------------------------------ state machine */

static void
fault(uint16_t code, const char* cause) {
    if (d.state == FAULT || d.state == FAULT_REACTION_ACTIVE) {
        return; /* the first fault's code stays */
    }
    OD_DRIVE.x603F_errorCode = code;
    set_state(FAULT_REACTION_ACTIVE, cause);
}

static void
quick_stop(const char* cause) {
    if (d.state == OPERATION_ENABLED) {
        set_state(QUICK_STOP_ACTIVE, cause); /* 11 */
    } else if (d.state == READY_TO_SWITCH_ON || d.state == SWITCHED_ON) {
        set_state(SWITCH_ON_DISABLED, cause); /* 7, 10 */
    }
}

static void
disable_voltage(const char* cause) {
    if (d.state == READY_TO_SWITCH_ON || d.state == SWITCHED_ON || d.state == OPERATION_ENABLED
        || d.state == QUICK_STOP_ACTIVE) {
        set_state(SWITCH_ON_DISABLED, cause); /* 7, 9, 10, 12 */
    }
}

static int
fault_cause_persists(void) {
    return drive_options.travel_m > 0.0 && fabs(d.x_m) > drive_options.travel_m;
}

static void
controlword(uint16_t cw) {
    int rising_reset = (cw & 0x80u) && !(d.last_cw & 0x80u);
    int changed = cw != d.last_cw;
    d.last_cw = cw;
    state_t s = d.state;
    if (drive_options.stuck_enabled && s == OPERATION_ENABLED && (cw & 0x8Fu) != 0x0Fu) {
        if (changed) {
            event("CONTROLWORD_IGNORED cw=0x%04X (--stuck-enabled)", cw);
        }
        return;
    }
    if (s == FAULT) {
        if (rising_reset) {
            if (fault_cause_persists()) {
                event("FAULT_RESET refused cause=travel x_m=%.6f", d.x_m);
                return;
            }
            CO_errorReset(d.co->em, EM_BIT_TRAVEL, 0);
            CO_errorReset(d.co->em, EM_BIT_TEMPERATURE, 0);
            OD_DRIVE.x603F_errorCode = 0;
            set_state(SWITCH_ON_DISABLED, "fault_reset"); /* 15 */
        }
        return;
    }
    if (s == FAULT_REACTION_ACTIVE || s == NOT_READY_TO_SWITCH_ON || (cw & 0x80u)) {
        return;
    }
    if ((cw & 0x02u) == 0x00u) {
        disable_voltage("controlword");
    } else if ((cw & 0x06u) == 0x02u) {
        quick_stop("controlword");
    } else if ((cw & 0x07u) == 0x06u) {
        if (s == SWITCH_ON_DISABLED || s == SWITCHED_ON || s == OPERATION_ENABLED) {
            set_state(READY_TO_SWITCH_ON, "controlword"); /* 2, 6, 8 */
        }
    } else if ((cw & 0x0Fu) == 0x07u) {
        if (s == READY_TO_SWITCH_ON || s == OPERATION_ENABLED) {
            set_state(SWITCHED_ON, "controlword"); /* 3, 5 */
        }
    } else if ((cw & 0x0Fu) == 0x0Fu) {
        if (s == READY_TO_SWITCH_ON || s == SWITCHED_ON) {
            set_state(OPERATION_ENABLED, "controlword"); /* 3 + 4, 4 */
        } else if (s == QUICK_STOP_ACTIVE && OD_DRIVE.x605A_quickStopOptionCode >= 5) {
            set_state(OPERATION_ENABLED, "controlword"); /* 16 */
        }
    }
}

/* 0x6007: what a lost connection (RPDO deadline, heartbeat) does. */
static void
abort_connection(uint16_t code, const char* cause) {
    int option = OD_DRIVE.x6007_abortConnectionOptionCode;
    event("ABORT_CONNECTION cause=%s option=%d state=%s", cause, option, STATE_NAMES[d.state]);
    if (option == 1) {
        fault(code, cause);
    } else if (option == 2) {
        disable_voltage(cause);
    } else if (option == 3) {
        quick_stop(cause);
    }
}

/* ------------------------------------------------------------------ OD extensions */

static ODR_t
write_controlword(OD_stream_t* stream, const void* buf, OD_size_t count, OD_size_t* countWritten) {
    ODR_t ret = OD_writeOriginal(stream, buf, count, countWritten);
    if (ret == ODR_OK) {
        advance_model(now_s()); /* the old force up to now */
        controlword(OD_DRIVE.x6040_controlword);
        update_outputs();
    }
    return ret;
}

static ODR_t
write_target(OD_stream_t* stream, const void* buf, OD_size_t count, OD_size_t* countWritten) {
    advance_model(now_s());
    ODR_t ret = OD_writeOriginal(stream, buf, count, countWritten);
    if (ret == ODR_OK) {
        update_outputs();
    }
    return ret;
}

static int16_t
value_i16(const void* buf, OD_size_t count) {
    return count >= 2 ? (int16_t)CO_getUint16(buf) : (int16_t)(int8_t)CO_getUint8(buf);
}

/* Range checks of the configuration objects (a value out of range: SDO abort 0x06090030). */
static ODR_t
write_checked(OD_stream_t* stream, const void* buf, OD_size_t count, OD_size_t* countWritten) {
    switch (stream->index) {
        case 0x6007: {
            int16_t v = value_i16(buf, count);
            if (v < 0 || v > 3) {
                return ODR_INVALID_VALUE;
            }
            break;
        }
        case 0x605A: {
            int16_t v = value_i16(buf, count);
            if (v < 0 || v > 8) {
                return ODR_INVALID_VALUE;
            }
            break;
        }
        case 0x605E: {
            int16_t v = value_i16(buf, count);
            if (v < 0 || v > 4) {
                return ODR_INVALID_VALUE;
            }
            break;
        }
        case 0x6060: {
            int8_t v = (int8_t)CO_getUint8(buf);
            if (v != 0 && v != 10) {
                return ODR_INVALID_VALUE; /* cyclic synchronous torque only */
            }
            break;
        }
        case 0x6076:
            if (count < 4 || CO_getUint32(buf) == 0) {
                return ODR_INVALID_VALUE;
            }
            break;
        default: break;
    }
    ODR_t ret = OD_writeOriginal(stream, buf, count, countWritten);
    if (ret == ODR_OK) {
        event("SDO_WRITE 0x%04X sub %u", stream->index, stream->subIndex);
        update_outputs();
    }
    return ret;
}

static OD_extension_t ext_controlword = {.object = NULL, .read = OD_readOriginal, .write = write_controlword};
static OD_extension_t ext_target = {.object = NULL, .read = OD_readOriginal, .write = write_target};
static OD_extension_t ext_checked[6];

/* ------------------------------------------------------------------ supervision */

static void
rpdo_received(void* object) {
    (void)object;
    d.t_last_rpdo = now_s();
    d.rpdos++;
}

static void
supervise(CO_t* co, double t) {
    CO_NMT_internalState_t nmt = CO_NMT_getInternalState(co->NMT);
    int operational = nmt == CO_NMT_OPERATIONAL;
    /* CiA 402 0x6007: "NMT stopped state entered" is one of the abort-connection events */
    if (nmt == CO_NMT_STOPPED && d.nmt != CO_NMT_STOPPED && d.nmt != CO_NMT_INITIALIZING) {
        event("NMT_STOPPED state=%s", STATE_NAMES[d.state]);
        if (d.state == OPERATION_ENABLED) {
            abort_connection(CO_EMC_COMMUNICATION, "nmt_stopped");
        }
    }
    d.nmt = nmt;
    if (!operational) {
        if (d.rpdo_timed_out) {
            CO_errorReset(co->em, CO_EM_RPDO_TIME_OUT, 0);
        }
        d.t_last_rpdo = 0.0; /* monitoring restarts with the first RPDO in OPERATIONAL */
        d.rpdo_timed_out = 0;
    } else {
        uint16_t timer_ms = OD_PERSIST_COMM.x1400_RPDOCommunicationParameter.eventTimer;
        int late = timer_ms > 0 && d.t_last_rpdo > 0.0 && (t - d.t_last_rpdo) * 1e3 > timer_ms;
        int stack_says = CO_isError(co->em, CO_EM_RPDO_TIME_OUT) && d.t_last_rpdo > 0.0;
        if ((late || stack_says) && !d.rpdo_timed_out) {
            d.rpdo_timed_out = 1;
            CO_errorReport(co->em, CO_EM_RPDO_TIME_OUT, CO_EMC_RPDO_TIMEOUT,
                           (uint32_t)((t - d.t_last_rpdo) * 1e6));
            event("RPDO_DEADLINE event_timer_ms=%u", timer_ms);
            abort_connection(CO_EMC_RPDO_TIMEOUT, "rpdo_deadline");
        } else if (d.rpdo_timed_out && timer_ms > 0 && (t - d.t_last_rpdo) * 1e3 <= timer_ms) {
            d.rpdo_timed_out = 0; /* RPDOs again */
            CO_errorReset(co->em, CO_EM_RPDO_TIME_OUT, 0);
            event("RPDO_RESUMED");
        }
    }
    int hb = CO_isError(co->em, CO_EM_HEARTBEAT_CONSUMER) || CO_isError(co->em, CO_EM_HB_CONSUMER_REMOTE_RESET);
    if (hb && !d.hb_lost) {
        event("HEARTBEAT_LOST consumer=0x%08X", (unsigned)OD_PERSIST_COMM.x1016_consumerHeartbeatTime[0]);
        abort_connection(CO_EMC_HEARTBEAT, "heartbeat_lost");
    } else if (!hb && d.hb_lost) {
        event("HEARTBEAT_RESUMED");
    }
    d.hb_lost = hb;
}

static void
local_faults(CO_t* co) {
    if (inject_over_temperature) {
        inject_over_temperature = 0;
        CO_errorReport(co->em, EM_BIT_TEMPERATURE, EMC_OVER_TEMPERATURE, 0);
        event("INJECTED over_temperature");
        fault(EMC_OVER_TEMPERATURE, "over_temperature");
    }
    if (silence_heartbeat) {
        silence_heartbeat = 0;
        OD_set_u16(OD_ENTRY_H1017, 0, 0, false); /* through CANopenNode's 0x1017 write: the producer stops */
        event("INJECTED heartbeat_silent");
    }
    if (fault_cause_persists() && d.state != FAULT && d.state != FAULT_REACTION_ACTIVE) {
        CO_errorReport(co->em, EM_BIT_TRAVEL, EMC_TRAVEL, (uint32_t)saturate_i32(d.x_m * 1e6));
        fault(EMC_TRAVEL, "travel_limit");
    }
}

/* Automatic transitions: 1 after power-on, 12 and 14 once the carriage stands still. */
static void
automatic(double t) {
    if (d.state == NOT_READY_TO_SWITCH_ON) {
        set_state(SWITCH_ON_DISABLED, "self_test");
    }
    if (d.state == QUICK_STOP_ACTIVE || d.state == FAULT_REACTION_ACTIVE) {
        int stopped = fabs(d.v_mps) < STANDSTILL_MPS || t - d.stop_started > STOP_TIMEOUT_S
                      || (d.state == FAULT_REACTION_ACTIVE && OD_DRIVE.x605E_faultReactionOptionCode == 0);
        if (stopped && d.state == FAULT_REACTION_ACTIVE) {
            set_state(FAULT, "stopped"); /* 14 */
        } else if (stopped && OD_DRIVE.x605A_quickStopOptionCode <= 4) {
            set_state(SWITCH_ON_DISABLED, "stopped"); /* 12 */
        }
    }
}

/* ------------------------------------------------------------------ CO_application.h */

static void
on_signal(int sig) {
    if (sig == SIGUSR1) {
        inject_over_temperature = 1;
    } else {
        silence_heartbeat = 1;
    }
}

CO_ReturnError_t
app_programStart(uint16_t* bitRate, uint8_t* nodeId, uint32_t* errInfo) {
    (void)bitRate;
    (void)nodeId;
    (void)errInfo;
    if (drive_options.log_path != NULL) {
        d.log = fopen(drive_options.log_path, "a");
        if (d.log == NULL) {
            perror(drive_options.log_path);
            return CO_ERROR_ILLEGAL_ARGUMENT;
        }
    }
    OD_DRIVE.x6402_motorType = drive_options.motor_type;
    OD_DRIVE.x6076_motorRatedTorque = drive_options.rated;
    if (drive_options.rotary) {
        OD_DRIVE.x6091_gearRatio.motorRevolutions = (uint32_t)lround(drive_options.gear_ratio * 1000.0);
        OD_DRIVE.x6091_gearRatio.shaftRevolutions = 1000;
        OD_DRIVE.x6092_feedConstant.feed = (uint32_t)lround(drive_options.feed_m_per_rev * drive_options.counts_per_m);
        OD_DRIVE.x6092_feedConstant.shaftRevolutions = 1;
    }
    OD_extension_init(OD_ENTRY_H6040, &ext_controlword);
    OD_extension_init(OD_ENTRY_H6071, &ext_target);
    OD_entry_t* checked[] = {OD_ENTRY_H6007, OD_ENTRY_H605A, OD_ENTRY_H605E, OD_ENTRY_H6060, OD_ENTRY_H6076,
                             OD_ENTRY_H6072};
    for (unsigned k = 0; k < sizeof(checked) / sizeof(checked[0]); k++) {
        ext_checked[k] = (OD_extension_t){.object = NULL, .read = OD_readOriginal, .write = write_checked};
        OD_extension_init(checked[k], &ext_checked[k]);
    }
    struct sigaction action;
    memset(&action, 0, sizeof(action));
    action.sa_handler = on_signal;
    sigaction(SIGUSR1, &action, NULL);
    sigaction(SIGUSR2, &action, NULL);
    d.state = NOT_READY_TO_SWITCH_ON;
    d.t_model = now_s();
    event("START motor=%s 0x6402=0x%04X 0x6076=%u mass_kg=%g damping_ns_per_m=%g travel_m=%g",
          drive_options.rotary ? "rotary" : "linear", drive_options.motor_type, drive_options.rated,
          drive_options.mass_kg, drive_options.damping_ns_per_m, drive_options.travel_m);
    return CO_ERROR_NO;
}

void
app_communicationReset(CO_t* co) {
    d.co = co;
    d.started = 0; /* the RPDO callback is set after CO_CANopenInitPDO: in the first app_programRt */
}

void
app_programEnd(void) {
    event("END state=%s rpdos=%lu syncs=%lu", STATE_NAMES[d.state], d.rpdos, d.syncs);
    if (d.log != NULL) {
        fclose(d.log);
    }
}

void
app_programAsync(CO_t* co, uint32_t timer1usDiff) {
    (void)co;
    (void)timer1usDiff;
}

void
app_programRt(CO_t* co, uint32_t timer1usDiff) {
    (void)timer1usDiff;
    CO_LOCK_OD(co->CANmodule);
    /* CANopenLinux calls this from its rt_thread whatever the main thread is doing, also
     * between app_communicationReset and CO_CANopenInitPDO, which clears RPDO[0]'s callback:
     * set it once the node is initialised (CANnormal is set after CO_CANopenInitPDO), or the
     * drive never sees an RPDO and its deadline never fires (a CI run: every kill missed). */
    if (!d.started && co->RPDO != NULL && co->CANmodule->CANnormal) {
        d.started = 1;
        CO_RPDO_initCallbackPre(&co->RPDO[0], NULL, rpdo_received);
        CO_SYNC_initCallbackPre(co->SYNC, NULL, sync_received);
    }
    double t = now_s();
    advance_model(t);
    automatic(t);
    local_faults(co);
    supervise(co, t);
    update_outputs();
    CO_UNLOCK_OD(co->CANmodule);
}
