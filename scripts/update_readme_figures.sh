#!/usr/bin/env bash
# README.md's table of headline figures, rebuilt from the files the measuring commands write:
# every line `<!-- figure: WHAT | VALUE -->` of those files becomes a row naming its file.
# The table sits between `<!-- figures:begin -->` and `<!-- figures:end -->` in README.md.
#   bash scripts/update_readme_figures.sh           rewrite the table
#   bash scripts/update_readme_figures.sh --check   exit 1 if README.md's table is not what the files say
# The files and their commands:
#   docs/slip_test.md      kiwi_slip_test ... --markdown docs/slip_test.md (docs/simulator.md)
#   docs/benchmarks.md     bash scripts/bench.sh
#   docs/performance.md    bash scripts/perf_report.sh
#   docs/firmware_size.md  firmware/build_arm.sh --markdown docs/firmware_size.md
#   docs/can_protocol.md   kiwi_bus_load --table (between its bus-load-table markers)
#   docs/soak.md           bash scripts/soak_report.sh
#   docs/estimation_measured.md
#                          kiwi_slip_route --config config/ethon.yaml --config config/tall_offset_robot.yaml
#                            --markdown docs/estimation_measured.md (docs/estimation.md)
#   docs/demo_runs.md      bash scripts/demo_runs.sh --runs 5 --markdown docs/demo_runs.md
#   docs/demo_runs_without_force_limits.md
#                          bash scripts/demo_runs.sh --runs 5 --force-limits false --markdown docs/demo_runs_without_force_limits.md
set -euo pipefail
src="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
mode="${1:-write}"
case "$mode" in write|--check) ;; *) echo "update_readme_figures.sh: unknown argument '$mode' (--check or nothing)" >&2; exit 2 ;; esac
/usr/bin/python3 - "$src" "$mode" <<'PY'
import re, sys
src, mode = sys.argv[1], sys.argv[2]
sources = ['docs/slip_test.md', 'docs/soak.md', 'docs/estimation_measured.md', 'docs/demo_runs.md', 'docs/demo_runs_without_force_limits.md',
           'docs/benchmarks.md', 'docs/performance.md', 'docs/firmware_size.md', 'docs/can_protocol.md']
figure = re.compile(r'^<!-- figure: (.+?) \| (.+?) -->$')
rows = []
for path in sources:
    try:
        lines = open('%s/%s' % (src, path), encoding='utf-8').read().splitlines()
    except FileNotFoundError:
        sys.exit('update_readme_figures.sh: %s is missing (the command that writes it is listed in this script)' % path)
    found = [figure.match(l) for l in lines]
    found = [m for m in found if m]
    if not found:
        sys.exit('update_readme_figures.sh: %s has no `<!-- figure: WHAT | VALUE -->` line' % path)
    rows += ['| %s | %s | [%s](%s) |' % (m.group(1), m.group(2), path, path) for m in found]
begin, end = '<!-- figures:begin -->', '<!-- figures:end -->'
block = '\n'.join([begin, '<!-- written by scripts/update_readme_figures.sh from the files linked: edit those, not this -->',
                   '| figure | value | measured by |', '|---|---|---|'] + rows + [end])
readme_path = '%s/README.md' % src
readme = open(readme_path, encoding='utf-8').read()
if readme.count(begin) != 1 or readme.count(end) != 1:
    sys.exit('update_readme_figures.sh: README.md needs exactly one %s ... %s block' % (begin, end))
updated = readme[:readme.index(begin)] + block + readme[readme.index(end) + len(end):]
if mode == '--check':
    if updated != readme:
        sys.exit('update_readme_figures.sh: README.md\'s figures differ from %s; run bash scripts/update_readme_figures.sh' % ', '.join(sources))
    print('update_readme_figures.sh: README.md\'s %d figures match their files' % len(rows))
elif updated != readme:
    open(readme_path, 'w', encoding='utf-8').write(updated)
    print('update_readme_figures.sh: README.md: %d figures written' % len(rows))
else:
    print('update_readme_figures.sh: README.md: %d figures, unchanged' % len(rows))
PY
