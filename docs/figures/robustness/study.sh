#!/bin/sh
# The README's "How robust is it?" study: one `beamrig robustness` sweep per effect, per beam
# and per observer variant; JSON and figures into this directory (~10 minutes on 2 busy cores).
# Runs are long (60 model time units, 10 s of the strip) so that a slowly growing mode shows.
# Baseline plant damping: plant.damping.modal_ratio 0.005 (a real beam's material damping;
# the undamped grid's highest modes would otherwise decide stability).
set -e
cd "$(dirname "$0")"
sweep() {  # NAME CONFIG VARY [--set …]
    name=$1 config=$2 vary=$3
    shift 3
    beamrig robustness "$config" --vary "$vary" --set plant.damping.modal_ratio=0.005 "$@" \
        --json --plot "$name" > "$name.json"
}
for variant in complete paper; do
    P="--set sim.scheme=energy --set time.duration=60 --set observer.variant=$variant"
    sweep paper-$variant-lag embedded:paper-observer plant.actuator.bandwidth_hz=0.03,0.05,0.07,0.1,0.15,0.2,0.3,0.5,1,3 $P
    sweep paper-$variant-delay embedded:paper-observer plant.actuator.delay_s=0,0.005,0.01,0.02,0.03,0.05,0.07,0.1,0.15,0.2 $P
    sweep paper-$variant-friction embedded:paper-observer plant.friction.coulomb_N=0,0.003,0.01,0.02,0.03,0.05,0.1,0.2 $P
    sweep paper-$variant-rotary embedded:paper-observer plant.rotary_inertia=0,0.003,0.01,0.03,0.1,0.3 $P
    sweep paper-$variant-noise-W embedded:paper-observer plant.sensor.noise.W=0,1.0e-4,3.0e-4,1.0e-3,3.0e-3,1.0e-2 $P
    sweep paper-$variant-noise-phi0 embedded:paper-observer plant.sensor.noise.phi0=0,1.0e-4,1.0e-3,1.0e-2,3.0e-2,1.0e-1 $P
done
S="--set time.duration=116.66"
sweep strip-lag embedded:aluminium-strip plant.actuator.bandwidth_hz=3,5,10,20,50,100,300,1000 $S
sweep strip-delay embedded:aluminium-strip plant.actuator.delay_s=0,0.0005,0.001,0.002,0.003,0.005,0.01,0.02 $S
sweep strip-friction embedded:aluminium-strip plant.friction.coulomb_N=0,0.01,0.03,0.1,0.3,1 $S
sweep strip-rotary embedded:aluminium-strip plant.rotary_inertia=0,1.0e-11,1.0e-10,1.0e-9,1.0e-8,1.0e-7 $S
sweep strip-noise-W embedded:aluminium-strip plant.sensor.noise.W=0,1.0e-6,1.0e-5,1.0e-4,1.0e-3 $S
sweep strip-noise-phi0 embedded:aluminium-strip plant.sensor.noise.phi0=0,1.0e-5,1.0e-4,1.0e-3,1.0e-2 $S
# drive.apply (issue 22): on_arrival acts after the loop's latency (tools/bench apply_delay:
# median 0.52 ms, p99 5.6 ms on this loaded host), on_sync one period (1 ms) after the sample;
# as transport delays of the 1 kHz loop (JSON only: strip-apply.json, paper-complete-apply.json)
beamrig robustness embedded:aluminium-strip --vary plant.actuator.delay_s=0,0.00052,0.001,0.002,0.0056 \
    --set plant.damping.modal_ratio=0.005 $S --json > strip-apply.json
beamrig robustness embedded:paper-observer --vary plant.actuator.delay_s=0,0.00052,0.001,0.0056 \
    --set sim.scheme=energy --set time.duration=60 --set time.dt=0.001 --set plant.damping.modal_ratio=0.005 \
    --json > paper-complete-apply.json
