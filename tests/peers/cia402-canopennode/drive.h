/* beamrig's CiA 402 test drive on CANopenNode: what drive_main.c parses and drive_app.c uses. */
#ifndef BEAMRIG_DRIVE_H
#define BEAMRIG_DRIVE_H

#include <stdint.h>

/* 0x6402 motor type of each --motor (CiA 402 has no "linear" code: 0x8001 is this drive's own,
 * manufacturer-specific; 0x000A is the standard sinusoidal PM brushless motor). */
#define MOTOR_TYPE_LINEAR 0x8001u
#define MOTOR_TYPE_ROTARY 0x000Au

typedef struct {
    double mass_kg;          /* carriage mass M (kg) */
    double damping_ns_per_m; /* viscous damping c (N s/m) */
    int rotary;              /* 0: linear motor (0x6076 in mN), 1: rotary on a screw (mNm) */
    uint16_t motor_type;     /* 0x6402 */
    uint32_t rated;          /* 0x6076: rated force mN (linear) or rated torque mNm (rotary) */
    double feed_m_per_rev;   /* rotary: screw lead, m per shaft revolution */
    double gear_ratio;       /* rotary: motor revolutions per shaft revolution */
    double counts_per_m;     /* 0x6064 position units per metre */
    double velocity_units_per_mps; /* 0x606C units per m/s */
    double travel_m;         /* |W| beyond this: fault 0x7300 (0: no limit) */
    const char* log_path;    /* event log (state changes, supervision), NULL: stderr */
    int stuck_enabled;       /* 1: no controlword takes it out of OPERATION ENABLED (the ESTOP test) */
} drive_options_t;

extern drive_options_t drive_options;

#endif
