# --help and -h for the package's shell scripts: a script's usage is its header comment
# (the comment lines after the #! line, with a line "Usage: …"). Sourced, not run:
#   source "$(dirname "${BASH_SOURCE[0]}")/help.sh"
#   kiwi_help_if_asked "${BASH_SOURCE[0]}" "$@"   # usage on stdout and exit 0 when asked

# The header comment of script $1, without the leading "# ".
kiwi_usage() {
  sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$1"
}

# Prints the usage of script $1 and exits 0 when one of the other arguments is -h or --help.
kiwi_help_if_asked() {
  local script=$1 arg
  shift
  for arg in "$@"; do
    case "$arg" in
      -h|--help) kiwi_usage "$script"; exit 0 ;;
    esac
  done
}
