# Sourced by the scripts that write measured figures (bench.sh, perf_report.sh).
# measured_at: one line saying when and under what load a measurement started — the machine
# is shared with other builds and tests, so the load is part of the result.
measured_at() {
  printf '%s; load average %s; %s cores' "$(date -u '+%Y-%m-%d %H:%M:%S UTC')" \
    "$(cut -d' ' -f1-3 /proc/loadavg)" "$(nproc)"
}
