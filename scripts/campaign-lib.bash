# Shared by scripts/campaign (GNU parallel) and scripts/campaign.sbatch (Slurm); sourced, not run.

# campaign_cell_options VAR COMPARE_OPTIONS...: VAR (an array) gets the options every cell takes,
# i.e. COMPARE_OPTIONS without those that choose the cells or the output of a whole run.
campaign_cell_options() {
  local -n _dst="$1"
  shift
  _dst=()
  while (($#)); do
    case "$1" in
      --scenario|--seeds|--estimators|--mode|--jobs|--json|--report) shift 2 || shift ;;
      --scenario=*|--seeds=*|--estimators=*|--mode=*|--jobs=*|--json=*|--report=*|--list-cells) shift ;;
      --cell|--cell=*) echo "campaign: --cell is for one cell; the campaign lists its own" >&2; return 2 ;;
      *) _dst+=("$1"); shift ;;
    esac
  done
}

# campaign_cell_file CELL: the cell's file name (every character outside [A-Za-z0-9._-] -> '_').
campaign_cell_file() {
  printf '%s.json' "$(printf '%s' "$1" | sed 's/[^A-Za-z0-9._-]/_/g')"
}

# campaign_check_and_merge QUADVIO OUT REPORT HINT: lists every cell of OUT/cells.txt that failed
# (from OUT/joblog, when there is one) or has no file in OUT/cells/, and returns 1 if there are
# any; else merges them in the list's order into OUT/merged.json (and OUT/report if REPORT is 1).
campaign_check_and_merge() {
  local quadvio="$1" out="$2" report="$3" hint="$4"
  local -A exitval=()
  if [ -s "$out/joblog" ]; then
    # Seq Host Starttime JobRuntime Send Receive Exitval Signal Command; a resumed job's last
    # line counts.
    while IFS=$'\t' read -r seq _ _ _ _ _ ev sig _; do
      [[ "$seq" =~ ^[0-9]+$ ]] || continue
      if [ "$sig" != "0" ]; then ev="signal $sig"; fi
      exitval[$seq]="$ev"
    done < "$out/joblog"
  fi
  local files=() bad=0 i=0 cell f
  while IFS= read -r cell; do
    [ -n "$cell" ] || continue
    i=$((i + 1))
    f="$out/cells/$(campaign_cell_file "$cell")"
    if [ -n "${exitval[$i]:-}" ] && [ "${exitval[$i]}" != "0" ]; then
      echo "campaign: FAILED cell $cell (exit ${exitval[$i]})" >&2
      bad=$((bad + 1))
    elif [ ! -s "$f" ]; then
      echo "campaign: MISSING cell $cell (no $f)" >&2
      bad=$((bad + 1))
    else
      files+=("$f")
    fi
  done < "$out/cells.txt"
  if ((bad)); then
    echo "campaign: $bad of $i cell(s) failed or missing, nothing merged; $hint" >&2
    return 1
  fi
  local rep=()
  if [ "$report" = 1 ]; then rep=(--report "$out/report"); fi
  "$quadvio" compare-merge "${files[@]}" --json "$out/merged.json" "${rep[@]}"
  echo "campaign: merged $i cell(s) into $out/merged.json"
}
