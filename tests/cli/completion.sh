#!/usr/bin/env bash
# `hybridlearn help completion`: the generated bash completion completes subcommands, every flag
# each subcommand's --help lists, and a choice flag's values from the schema.
# Usage: completion.sh HYBRIDLEARN
set -euo pipefail
hl=$1
source <("$hl" help completion)
complete_words() {  # the words of a command line, the last one being completed
  COMP_WORDS=("$@")
  COMP_CWORD=$(( $# - 1 ))
  COMPREPLY=()
  _hybridlearn
  printf '%s\n' "${COMPREPLY[@]}"
}
fail() { echo "FAIL: $*"; exit 1; }
[ "$(complete_words hybridlearn tra)" = train ] || fail "'tra' did not complete to train"
[ "$(complete_words hybridlearn train --boundari)" = --boundaries ] || fail "--boundari did not complete to --boundaries"
complete_words hybridlearn train --mode "" | grep -qx steady || fail "--mode values lack steady"
[ "$(complete_words hybridlearn train --system ser)" = serpent ] || fail "--system ser did not complete"
[ "$(complete_words hybridlearn train --keep-best t)" = true ] || fail "a boolean flag's value"
checked=0
for sub in train sweep simulate search robot merge; do
  offered=$(complete_words hybridlearn "$sub" --)
  for flag in $("$hl" "$sub" --help | grep -oE '^  +--[a-z0-9-]+' | tr -d ' '); do
    grep -qx -- "$flag" <<< "$offered" || fail "$sub: $flag is in --help but not completed"
    checked=$((checked + 1))
  done
done
[ "$checked" -gt 100 ] || fail "only $checked flags checked"
echo "PASS (completion): $checked flags of 6 subcommands, subcommands and choice values"
