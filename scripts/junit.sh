# JUnit XML for the checks the scripts run themselves (the fuzzers, catkin_lint, the install
# space), written into the catkin test results so that catkin_test_results counts them with
# the catkin tests. Sourced:
#   junit_begin SUITE; junit_case NAME SECONDS [FAILURE_MESSAGE] ...; junit_end FILE

junit_escape() {
  local text=$1
  text=${text//&/&amp;}
  text=${text//</&lt;}
  text=${text//>/&gt;}
  text=${text//\"/&quot;}
  printf '%s' "$text"
}

junit_begin() {
  junit_suite=$1
  junit_cases=()
  junit_failures=0
  junit_seconds=0
}

# One test case; a third argument makes it a failure with that message.
junit_case() {
  local name seconds=$2 failure=""
  name=$(junit_escape "$1")
  if [ $# -ge 3 ]; then
    failure="<failure message=\"$(junit_escape "$3")\"/>"
    junit_failures=$((junit_failures + 1))
  fi
  junit_cases+=("  <testcase classname=\"$junit_suite\" name=\"$name\" time=\"$seconds\">$failure</testcase>")
  junit_seconds=$((junit_seconds + seconds))
}

junit_end() {
  local file=$1
  mkdir -p "$(dirname "$file")"
  {
    echo '<?xml version="1.0" encoding="UTF-8"?>'
    echo "<testsuite name=\"$junit_suite\" tests=\"${#junit_cases[@]}\" failures=\"$junit_failures\" errors=\"0\" time=\"$junit_seconds\">"
    printf '%s\n' "${junit_cases[@]}"
    echo '</testsuite>'
  } >"$file"
}
