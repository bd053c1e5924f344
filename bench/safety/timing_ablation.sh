#!/usr/bin/env bash
# The real-world profile's unsafety, knob by knob, and what the action path's command timing does
# about it (docs/safety.md, "Command timing"). Each row is a copy of configs/sim/real_world.yaml
# with one group of knobs set back to nominal; each is run with the path as it was (the command
# assumed to start at once: --latency-s 0) and with the timing identified on line, for the shipped
# policy (scripted_striker, deterministic) and for uniformly random actions
# (policy_constraint_probe), and identified without the residual margin (ATACOM's rows not
# tightened: --residual-margin-periods 0 --residual-margin-scale 0). Figures on the plant's true
# joint state and on the joint states the path sees. In process, one core, about 5 minutes with
# the defaults.
#
#   bench/safety/timing_ablation.sh [--episodes 200] [--seeds "1000 2000"] [--random-episodes 100]
#                                   [--build build] [--driver next_segment|on_arrival]
set -euo pipefail
cd "$(dirname "$0")/../.."
episodes=200 seeds="1000 2000" random_episodes=100 build=build driver=next_segment
while [[ $# -gt 0 ]]; do
  case "$1" in
    --episodes) episodes="$2"; shift 2 ;;
    --seeds) seeds="$2"; shift 2 ;;
    --random-episodes) random_episodes="$2"; shift 2 ;;
    --build) build="$2"; shift 2 ;;
    --driver) driver="$2"; shift 2 ;;
    *) echo "timing_ablation: unknown option $1" >&2; exit 2 ;;
  esac
done
root=$(pwd)
tmp=$(mktemp -d /tmp/timing_ablation.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/sim"
cp configs/sim/*.yaml "$tmp/sim/"
sed -i "s/^command_start: .*/command_start: $driver/" "$tmp/sim/driver.yaml"
grep -q "^command_start: $driver" "$tmp/sim/driver.yaml" || { echo "timing_ablation: driver.yaml has no command_start" >&2; exit 2; }

# variant NAME 'sed expressions...' : a copy of real_world.yaml
variant() {
  local name="$1"; shift
  cp configs/sim/real_world.yaml "$tmp/sim/$name.yaml"
  local e
  for e in "$@"; do sed -i "$e" "$tmp/sim/$name.yaml"; done
  sed -i "s/^name: .*/name: $name/" "$tmp/sim/$name.yaml"
}
variant rw_no_command_delay 's/^  command_delay_s: .*/  command_delay_s: 0.0/'
variant rw_no_actuator_delay 's/^  actuator_delay_ticks: .*/  actuator_delay_ticks: 0/'
variant rw_nominal_damping_friction 's/^  joint_damping_scale: .*/  joint_damping_scale: 1.0/' \
  's/^  joint_friction_scale: .*/  joint_friction_scale: 1.0/'
variant rw_nominal_joint_sensors 's/^  joint_position_noise_std: .*/  joint_position_noise_std: 0.0/' \
  's/^  joint_velocity_noise_std: .*/  joint_velocity_noise_std: 0.0/' \
  's/^  joint_velocity_filter_ratio: .*/  joint_velocity_filter_ratio: 1.0/' \
  's/^  joint_state_latency_s: .*/  joint_state_latency_s: 0.0/'
variant rw_nominal_robot 's/^  command_delay_s: .*/  command_delay_s: 0.0/' \
  's/^  actuator_delay_ticks: .*/  actuator_delay_ticks: 0/' \
  's/^  joint_damping_scale: .*/  joint_damping_scale: 1.0/' 's/^  joint_friction_scale: .*/  joint_friction_scale: 1.0/'
for f in "$tmp"/sim/rw_*.yaml; do
  if cmp -s "$f" configs/sim/real_world.yaml; then echo "timing_ablation: $f unchanged (a knob was renamed?)" >&2; exit 2; fi
done
sed -e "s#^sim_config_dir: .*#sim_config_dir: $tmp/sim#" -e "s#^safety_config: .*#safety_config: $root/configs/safety/safety.yaml#" \
  configs/hitting_task/task.yaml > "$tmp/task.yaml"

profiles="nominal real_world rw_no_command_delay rw_no_actuator_delay rw_nominal_damping_friction rw_nominal_joint_sensors rw_nominal_robot"
policy=configs/policy/pretrained_nominal.pt
echo "driver command_start: $driver; $episodes starts per seed (seeds $seeds), $random_episodes random-action episodes"
echo
echo "| profile | path timing | success (per seed) | largest value, true (per seed) | episodes above 1e-4, true | largest value, seen | episodes above 1e-4, seen | latency the path used | random actions: largest true / episodes above 1e-4 (of $random_episodes) |"
echo "|---|---|---|---|---|---|---|---|---|"
for p in $profiles; do
  for timing in assumed_zero identified_no_margin identified; do
    args=()
    [[ $timing == assumed_zero ]] && args=(--latency-s 0 --residual-margin-periods 0 --residual-margin-scale 0)
    [[ $timing == identified_no_margin ]] && args=(--residual-margin-periods 0 --residual-margin-scale 0)
    succ="" worst="" above="" worst_seen="" above_seen="" lat=""
    for s in $seeds; do
      out=$("$build/bin/scripted_striker" --task "$tmp/task.yaml" --profile "$p" --policy "$policy" --episodes "$episodes" \
        --seed "$s" "${args[@]}")
      succ+="$(sed -n 's/^  success \([0-9.]*\) .*/\1/p' <<<"$out") "
      worst+="$(sed -n 's/^  largest constraint value \([-+0-9.e]*\) .*/\1/p' <<<"$out") "
      above+="$(sed -n 's/.*episodes with a violation \([0-9]*\),.*/\1/p' <<<"$out") "
      worst_seen+="$(sed -n 's/.*sees: largest constraint value \([-+0-9.e]*\),.*/\1/p' <<<"$out") "
      above_seen+="$(sed -n 's/.*sees: .*episodes above [0-9e.+-]* \([0-9]*\)$/\1/p' <<<"$out") "
      lat+="$(sed -n 's/.*the path predicts with latency \([0-9.]*\) ms.*/\1/p' <<<"$out") "
    done
    rnd=$("$build/bin/policy_constraint_probe" --task "$tmp/task.yaml" --profile "$p" --scripted random --episodes "$random_episodes" \
      --seed 1000 "${args[@]}" 2>/dev/null | sed -n 's/^episodes with a violation (any tick): \([0-9]*\) \/ [0-9]*; largest \([-+0-9.e]*\) .*/\2 \/ \1/p')
    echo "| $p | $timing | ${succ% } | ${worst% } | ${above% } | ${worst_seen% } | ${above_seen% } | ${lat% } ms | $rnd |"
  done
done
