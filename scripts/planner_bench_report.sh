#!/usr/bin/env bash
# The planner benchmark's own set: kiwi_planner_bench over every world (the demo room, the
# office, the warehouse map, the maze) x laser (360 deg, 270 deg forward) x robot (Ethon, the
# taller robot with an offset CoG), both planners, N sequences of 3 goals each (default 20),
# the kinematic robot; runs them in parallel (one job per core) and writes one table per world
# and the targets' verdicts into FILE (default docs/planner_bench.md); the JSON of each run
# stays in $KIWI_WS/planner_bench/. Needs the built workspace (bash scripts/test.sh, or
# catkin_make). --plant physics runs the simulator's physics instead (slower).
# --planner dwa|nd|all: only that planner's rows (default all).
# --add: keep the other planners' rows of the previous run (in $KIWI_WS/planner_bench/) and
# report them too, e.g. --planner dwa, then --planner nd --add: both in one report.
# The full set is long (hours on a 2-core machine: the report states the run time it measured
# per row and what the full set would take at that rate). --quick is the documented reduced
# mode: 3 sequences per row (the report says so; the targets ask for >= 20).
# Usage: bash scripts/planner_bench_report.sh [--sequences N] [--quick] [--seed S] [--planner dwa|nd|all]
#                                             [--plant kinematic|physics] [--jobs J] [--add] [FILE]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$here/help.sh"
kiwi_help_if_asked "${BASH_SOURCE[0]}" "$@"
source "$here/setup.sh"
sequences=20 seed=1 plant=kinematic jobs="$(nproc)" out="" planner_set="dwa nd" add=0
while [ $# -gt 0 ]; do
  case "$1" in
    --sequences) sequences="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --quick) sequences=3; shift ;;
    --planner)
      case "$2" in
        dwa|nd) planner_set="$2" ;;
        all) planner_set="dwa nd" ;;
        *) echo "planner_bench_report.sh: --planner: dwa, nd or all (got '$2')" >&2; exit 2 ;;
      esac
      shift 2 ;;
    --plant) plant="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --add) add=1; shift ;;
    -*) echo "planner_bench_report.sh: unknown option $1 (--help)" >&2; exit 2 ;;
    *) out="$1"; shift ;;
  esac
done
out="${out:-$KIWI_SRC_DIR/docs/planner_bench.md}"
bench="$KIWI_WS/devel/lib/kiwi_controller/kiwi_planner_bench"
[ -x "$bench" ] || { echo "planner_bench_report.sh: $bench not built (catkin_make in $KIWI_WS)" >&2; exit 1; }
dir="$KIWI_WS/planner_bench"
if [ "$add" = 1 ]; then
  # The rows kept must have been run the same way.
  read -r k_sequences k_seed _ k_plant _ <"$dir/commands" 2>/dev/null ||
    { echo "planner_bench_report.sh: --add: no previous run in $dir" >&2; exit 2; }
  [ "$k_sequences $k_seed $k_plant" = "$sequences $seed $plant" ] ||
    { echo "planner_bench_report.sh: --add: the previous run used --sequences $k_sequences --seed $k_seed --plant $k_plant" >&2; exit 2; }
  for p in $planner_set; do rm -f "$dir"/*__"$p".json "$dir"/*__"$p".log "$dir"/*__"$p".seconds; done
else
  rm -rf "$dir"
fi
mkdir -p "$dir"
[ "$add" = 1 ] || : >"$dir/commands"
worlds="config/demo_world.yaml worlds/office.yaml worlds/warehouse.yaml worlds/maze.yaml"
robots="config/ethon.yaml config/tall_offset_robot.yaml"
jobs_file="$dir/jobs"
: >"$jobs_file"
for w in $worlds; do for l in 360 270; do for r in $robots; do for p in $planner_set; do
  name="$(basename "$w" .yaml)__${l}__$(basename "$r" .yaml)__$p"
  echo "$name $KIWI_SRC_DIR/$w $l $KIWI_SRC_DIR/$r $p" >>"$jobs_file"
done; done; done; done
start=$(date +%s)
# One run per line: name world laser robot planner.
xargs -P "$jobs" -L 1 bash -c '
  name=$0 world=$1 laser=$2 robot=$3 planner=$4
  row_start=$(date +%s)
  "'"$bench"'" --world "$world" --laser-fov-deg "$laser" --robot "$robot" --planner "$planner" \
    --sequences '"$sequences"' --seed '"$seed"' --plant '"$plant"' --json "'"$dir"'/$name.json" \
    >"'"$dir"'/$name.log" 2>&1 || { echo "failed: $name (log '"$dir"'/$name.log)" >&2; exit 255; }
  echo $(( $(date +%s) - row_start )) >"'"$dir"'/$name.seconds"
  echo "done: $name"' <"$jobs_file"
elapsed=$(( $(date +%s) - start ))
planner_arg_run=$([ "$planner_set" = "dwa nd" ] && echo all || echo "$planner_set")
# Each run that wrote rows into $dir: its command, how long it took, on how many jobs.
echo "$sequences $seed $planner_arg_run $plant $add $elapsed $jobs" >>"$dir/commands"
python3 - "$dir" "$out" "$sequences" "$jobs" <<'PY'
import json, os, sys
d, out, sequences, jobs = sys.argv[1:5]
runs = []
for f in sorted(os.listdir(d)):
    if not f.endswith('.json'):
        continue
    world, laser, robot, planner = f[:-5].split('__')
    m = json.load(open(os.path.join(d, f)))['planners'][planner]
    runs.append((world, laser, robot, planner, m))
present = sorted(set(r[3] for r in runs))
planner_arg = 'all' if present == ['dwa', 'nd'] else ' '.join(present)
commands = []
for line in open(os.path.join(d, 'commands')).read().split('\n'):
    if not line.strip():
        continue
    c_seq, c_seed, c_planner, c_plant, c_add, c_elapsed, c_jobs = line.split()
    commands.append('`bash scripts/planner_bench_report.sh --sequences %s --seed %s --planner %s --plant %s%s` (%s s on %s jobs)' % (
        c_seq, c_seed, c_planner, c_plant, ' --add' if c_add == '1' else '', c_elapsed, c_jobs))
targets_ok = True
row_seconds = [int(open(os.path.join(d, f)).read()) for f in os.listdir(d) if f.endswith('.seconds')]
full_rows = 32
lines = ['# Planner benchmark: every world, laser, robot and planner', '',
         'Generated by %s.' % ', then '.join(commands),
         'The rows took %d s of run time together, %.0f s per row on average: the full set, %d rows at 20 sequences, would take' % (sum(row_seconds), sum(row_seconds) / max(1, len(row_seconds)), full_rows),
         'about %.0f min of run time at that rate, %.0f min on %s jobs.' % (sum(row_seconds) / max(1, len(row_seconds)) * full_rows * 20.0 / int(sequences) / 60.0, sum(row_seconds) / max(1, len(row_seconds)) * full_rows * 20.0 / int(sequences) / 60.0 / int(jobs), jobs)]
if int(sequences) < 20:
    lines += ['', '**Reduced mode: %s sequences per row, not the >= 20 the targets ask for; a verdict here holds for these sequences only.**' % sequences]
if planner_arg != 'all':
    lines += ['', 'Only the %s rows were run.' % planner_arg]
lines += ['',
         '`kiwi_planner_bench` per row (its `--json` in `$KIWI_WS/planner_bench/`), %s sequences of 3 goals drawn between' % sequences,
         'points the global planner connects; each goal driven along the global path with obstacle memory (as the nodes do).',
         'Lasers: 0.5 deg beams over 360 deg or 270 deg forward, 8 m. "vs worst": time over the worst-direction constant',
         'limits\' on the sequences all modes completed; "vs optimal": executed leg time over its time-optimal traversal',
         '(TOPP-RA under the same limits, src/planners/time_optimal_path.cpp). Slip: the commanded rate outside the true-mu',
         'slip space (kinematic robot) or wheels slipping (physics). Phase-space limits unless a column says otherwise.', '']
by_world = {}
for r in runs:
    by_world.setdefault(r[0], []).append(r)
for world in sorted(by_world):
    lines += ['## %s' % world, '',
              '| laser | robot | planner | goals reached / with path | sequences done | collisions | slip [s] | vs worst | vs optimal | min clearance [m] | worst mode: reached, collisions | average mode: slip [s] | targets |',
              '|---|---|---|---|---|---|---|---|---|---|---|---|---|']
    for (w, laser, robot, planner, m) in sorted(by_world[world], key=lambda r: (r[1], r[2], r[3])):
        p, wst, avg = m['phase'], m['worst'], m['average']
        f = lambda x, fmt: ('n/a' if x is None else fmt % x)
        missed = [name for name, good in (
            ('collisions', p['collisions'] == 0),
            ('goals', p['goals_reached'] >= 0.95 * p['goals_with_path']),
            ('slip', p['slip_time_s'] == 0),
            ('vs worst', p['time_vs_worst'] is not None and p['time_vs_worst'] <= 0.80),
            ('vs optimal', p['time_vs_optimal'] is not None and p['time_vs_optimal'] <= 1.15)) if not good]
        targets_ok &= not missed
        lines.append('| %s deg | %s | %s | %d / %d | %d / %d | %d | %.2f | %s | %s | %.3f | %d / %d, %d | %.2f | %s |' % (
            laser, robot, planner, p['goals_reached'], p['goals_with_path'], p['sequences_done'], p['sequences'],
            p['collisions'], p['slip_time_s'], f(p['time_vs_worst'], '%.3f'), f(p['time_vs_optimal'], '%.3f'),
            p['min_clearance_m'], wst['goals_reached'], wst['goals_with_path'], wst['collisions'], avg['slip_time_s'],
            'met' if not missed else 'missed: ' + ', '.join(missed)))
    lines.append('')
met = sum(1 for r in runs if r[4]['phase']['collisions'] == 0)
lines += ['## Targets (phase-space limits, every row)', '',
          '0 collisions; >= 95 % of the goals with a path reached; 0 slip; time <= 80 % of the worst-direction limits\'; <= 1.15 x',
          'the time-optimal traversal. Rows with 0 collisions: %d of %d. All targets met in every row: %s.' % (met, len(runs), 'yes' if targets_ok else 'no'), '']
open(out, 'w').write('\n'.join(lines))
print('planner_bench_report.sh: wrote %s (%d runs, all targets met: %s)' % (out, len(runs), 'yes' if targets_ok else 'no'))
PY
