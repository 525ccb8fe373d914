#!/usr/bin/env bash
# The main job. Until the simulator and the node exist (issues 3–4), it prints the Ethon
# robot's limits: the design report and the reserves of a few example motions.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
kiwi_setup
config="${1:-$KIWI_SRC_DIR/config/ethon.yaml}"
design="$KIWI_WS/devel/lib/kiwi_controller/kiwi_design"

echo "== Design report of $config (kiwi_design report) =="
"$design" report --config "$config"
echo
echo "== At 0.5 m/s forward, asking for 2 m/s² forward (kiwi_design reserves) =="
"$design" reserves --config "$config" --velocity 0.5 0 0 --accel 2 0 0
echo
echo "== Turning at 1 m/s on a 0.63 m radius, holding speed: friction cannot (projection) =="
"$design" reserves --config "$config" --velocity 1.0 0 1.6 --accel 0 0 0
