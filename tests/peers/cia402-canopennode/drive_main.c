/*
 * Command line of beamrig's CiA 402 test drive: the drive's own options (the carriage and
 * the motor), then CANopenLinux's own main (CO_main_basic.c, built with -Dmain=canopend_main)
 * with the rest: <CAN interface> -i <node id> ...
 *
 * usage: beamrig-cia402-drive [--mass KG] [--damping NS_PER_M] [--motor linear|rotary]
 *            [--motor-type CODE] [--rated MN_OR_MNM] [--feed-m-per-rev M] [--gear-ratio R]
 *            [--counts-per-m N] [--velocity-units-per-mps N] [--travel-m M] [--log FILE]
 *            [--stuck-enabled 0|1] [--] IFACE -i NODE_ID
 *
 * --stuck-enabled 1: a drive whose controlword path is stuck once enabled (it ignores every
 * controlword that would leave OPERATION ENABLED; its 0x6007 reactions still act): what
 * beamrig's ESTOP (NMT Stop, PROTOCOL.md §12) is for.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "drive.h"

int canopend_main(int argc, char* argv[]);

drive_options_t drive_options = {
    .mass_kg = 0.58,
    .damping_ns_per_m = 2.0,
    .rotary = 0,
    .motor_type = 0,
    .rated = 20000,
    .feed_m_per_rev = 0.0,
    .gear_ratio = 1.0,
    .counts_per_m = 1.0e6,
    .velocity_units_per_mps = 1.0e6,
    .travel_m = 0.1,
    .log_path = NULL,
};

static void
usage_error(const char* option, const char* value, const char* why) {
    fprintf(stderr, "beamrig-cia402-drive: %s %s: %s\n", option, value ? value : "", why);
    exit(2);
}

static double
number(const char* option, const char* text, double low, int low_inclusive) {
    char* end = NULL;
    errno = 0;
    double value = strtod(text, &end);
    if (errno != 0 || end == text || *end != '\0' || !isfinite(value)) {
        usage_error(option, text, "not a number");
    }
    if (low_inclusive ? value < low : value <= low) {
        usage_error(option, text, low_inclusive ? "must be >= 0" : "must be > 0");
    }
    return value;
}

int
main(int argc, char* argv[]) {
    char** rest = calloc((size_t)argc + 1, sizeof(char*));
    int n_rest = 0;
    int explicit_type = 0;
    rest[n_rest++] = argv[0];
    int i = 1;
    for (; i < argc; i++) {
        const char* opt = argv[i];
        if (strcmp(opt, "--") == 0) {
            i++;
            break;
        }
        if (strncmp(opt, "--", 2) != 0 || strcmp(opt, "--help") == 0) {
            break; /* CANopenLinux's arguments from here on */
        }
        if (i + 1 >= argc) {
            usage_error(opt, NULL, "needs a value");
        }
        const char* value = argv[++i];
        if (strcmp(opt, "--mass") == 0) {
            drive_options.mass_kg = number(opt, value, 0.0, 0);
        } else if (strcmp(opt, "--damping") == 0) {
            drive_options.damping_ns_per_m = number(opt, value, 0.0, 1);
        } else if (strcmp(opt, "--motor") == 0) {
            if (strcmp(value, "linear") == 0) {
                drive_options.rotary = 0;
            } else if (strcmp(value, "rotary") == 0) {
                drive_options.rotary = 1;
            } else {
                usage_error(opt, value, "expected linear or rotary");
            }
        } else if (strcmp(opt, "--motor-type") == 0) {
            double code = number(opt, value, 0.0, 1);
            if (code > 0xFFFF || code != floor(code)) {
                usage_error(opt, value, "0x6402 is an unsigned 16-bit code");
            }
            drive_options.motor_type = (uint16_t)code;
            explicit_type = 1;
        } else if (strcmp(opt, "--rated") == 0) {
            double rated = number(opt, value, 0.0, 0);
            if (rated > 0xFFFFFFFFu || rated != floor(rated)) {
                usage_error(opt, value, "0x6076 is an unsigned 32-bit integer (mN or mNm)");
            }
            drive_options.rated = (uint32_t)rated;
        } else if (strcmp(opt, "--feed-m-per-rev") == 0) {
            drive_options.feed_m_per_rev = number(opt, value, 0.0, 0);
        } else if (strcmp(opt, "--gear-ratio") == 0) {
            drive_options.gear_ratio = number(opt, value, 0.0, 0);
        } else if (strcmp(opt, "--counts-per-m") == 0) {
            drive_options.counts_per_m = number(opt, value, 0.0, 0);
        } else if (strcmp(opt, "--velocity-units-per-mps") == 0) {
            drive_options.velocity_units_per_mps = number(opt, value, 0.0, 0);
        } else if (strcmp(opt, "--travel-m") == 0) {
            drive_options.travel_m = number(opt, value, 0.0, 1);
        } else if (strcmp(opt, "--log") == 0) {
            drive_options.log_path = value;
        } else if (strcmp(opt, "--stuck-enabled") == 0) {
            drive_options.stuck_enabled = (int)number(opt, value, 0.0, 1) != 0;
        } else {
            usage_error(opt, NULL, "unknown option");
        }
    }
    if (drive_options.rotary && drive_options.feed_m_per_rev <= 0.0) {
        usage_error("--motor", "rotary", "needs --feed-m-per-rev (the screw lead that turns torque into force)");
    }
    if (!explicit_type) {
        drive_options.motor_type = drive_options.rotary ? MOTOR_TYPE_ROTARY : MOTOR_TYPE_LINEAR;
    }
    for (; i < argc; i++) {
        rest[n_rest++] = argv[i];
    }
    rest[n_rest] = NULL;
    return canopend_main(n_rest, rest);
}
