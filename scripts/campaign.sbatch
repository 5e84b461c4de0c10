#!/usr/bin/env bash
#SBATCH --job-name=quadvio-cell
#SBATCH --cpus-per-task=1
#SBATCH --ntasks=1
# A `quadvio compare` campaign as a Slurm job array (docs/campaigns.md): array task i runs line
# i+1 of DIR/cells.txt (`quadvio compare --list-cells`), and a merge job that starts only once
# every task has succeeded (--dependency=afterok) runs `quadvio compare-merge`.
#
# Submit (on a login node; DIR must be on a file system the compute nodes share):
#   scripts/campaign.sbatch submit [--out DIR] [--report] [--quadvio PATH] [--cells FILE]
#                                  [--sbatch "EXTRA SBATCH OPTIONS"] -- COMPARE_OPTIONS...
#   scripts/campaign.sbatch submit --resume --out DIR [--sbatch ...]   # only the missing cells
#   scripts/campaign.sbatch merge --out DIR      # by hand: lists failed/missing cells, or merges
# It prints the array job's and the merge job's ids. Task logs: DIR/logs/<array>_<index>.log,
# the merge's DIR/logs/merge_<job>.log; the result DIR/merged.json. If a task fails, the merge
# job is cancelled (--kill-on-invalid-dep); `submit --resume` then runs an array over the cells
# that have no file yet (DIR/missing.txt) and a merge of all of them.
# Slurm itself runs this file with QUADVIO_CAMPAIGN_STEP=cell (array tasks) or =merge.
set -euo pipefail

step="${QUADVIO_CAMPAIGN_STEP:-${1:-}}"
if [ "$step" = cell ] || [ "$step" = merge ] && [ -n "${QUADVIO_CAMPAIGN_DIR:-}" ]; then
  # Inside Slurm: this is the spooled copy; everything else comes from DIR/campaign.env.
  out="$QUADVIO_CAMPAIGN_DIR"
  # shellcheck source=/dev/null
  source "$out/campaign.env"  # quadvio, root, report, cell_opts
  # shellcheck source=scripts/campaign-lib.bash
  source "$root/scripts/campaign-lib.bash"
  if [ "$step" = cell ]; then
    list="$out/${QUADVIO_CAMPAIGN_LIST:-cells.txt}"
    cell="$(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" "$list")"
    [ -n "$cell" ] || { echo "campaign: no line $((SLURM_ARRAY_TASK_ID + 1)) in $list" >&2; exit 2; }
    echo "campaign: task $SLURM_ARRAY_TASK_ID on $(hostname): cell $cell"
    exec "$quadvio" compare --cell "$cell" "${cell_opts[@]}" --json "$out/cells/$(campaign_cell_file "$cell")"
  fi
  campaign_check_and_merge "$quadvio" "$out" "$report" "resubmit the missing cells"
  exit 0
fi

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=scripts/campaign-lib.bash
source "$root/scripts/campaign-lib.bash"
[ $# -ge 1 ] || { sed -n '2,19p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
cmd="$1"
shift
out="campaign"
report=0
resume=0
cells_file=""
extra=""
quadvio="${QUADVIO_BINARY:-${QUADVIO_BUILD_DIR:-$root/build}/bin/quadvio}"
while (($#)); do
  case "$1" in
    --out) out="$2"; shift 2 ;;
    --report) report=1; shift ;;
    --resume) resume=1; shift ;;
    --cells) cells_file="$2"; shift 2 ;;
    --quadvio) quadvio="$2"; shift 2 ;;
    --sbatch) extra="$2"; shift 2 ;;
    --) shift; break ;;
    *) echo "campaign.sbatch: unknown option '$1' (compare options go after --)" >&2; exit 2 ;;
  esac
done
mkdir -p "$out/cells" "$out/logs"
out="$(cd "$out" && pwd)"

# DIR/missing.txt: the cells of DIR/cells.txt without a cell file.
list_missing() {
  : > "$out/missing.txt"
  while IFS= read -r cell; do
    [ -z "$cell" ] || [ -s "$out/cells/$(campaign_cell_file "$cell")" ] || echo "$cell" >> "$out/missing.txt"
  done < "$out/cells.txt"
}
if [ "$cmd" = merge ]; then
  # By hand, after a failed task: which cells failed or are missing, else the merge.
  # shellcheck source=/dev/null
  source "$out/campaign.env"
  list_missing
  campaign_check_and_merge "$quadvio" "$out" "$report" "run them: $0 submit --resume --out $out"
  exit $?
fi
[ "$cmd" = submit ] || { echo "campaign.sbatch: expected 'submit' or 'merge', not '$cmd'" >&2; exit 2; }
command -v sbatch >/dev/null || { echo "campaign.sbatch: sbatch not found (Slurm client)" >&2; exit 2; }
[ -x "$quadvio" ] || { echo "campaign.sbatch: no quadvio binary at $quadvio (--quadvio PATH)" >&2; exit 2; }
quadvio="$(cd "$(dirname "$quadvio")" && pwd)/$(basename "$quadvio")"

if ((resume)); then
  # The same campaign (DIR/campaign.env, DIR/cells.txt); only the cells without a file run.
  [ -s "$out/campaign.env" ] || { echo "campaign.sbatch: nothing to resume in $out" >&2; exit 2; }
  # shellcheck source=/dev/null
  source "$out/campaign.env"
  list_missing
  run_list=missing.txt
else
  campaign_cell_options cell_opts "$@"
  if [ -n "$cells_file" ]; then
    [ "$cells_file" -ef "$out/cells.txt" ] || cp "$cells_file" "$out/cells.txt"
  else
    "$quadvio" compare --list-cells "$@" > "$out/cells.txt"
  fi
  # A fresh campaign: no cell file of an earlier one may count.
  while IFS= read -r cell; do
    [ -z "$cell" ] || rm -f "$out/cells/$(campaign_cell_file "$cell")"
  done < "$out/cells.txt"
  {
    printf 'quadvio=%q\nroot=%q\nreport=%q\ncell_opts=(' "$quadvio" "$root" "$report"
    for a in "${cell_opts[@]}"; do printf ' %q' "$a"; done
    printf ' )\n'
  } > "$out/campaign.env"
  run_list=cells.txt
fi
n="$(grep -c . "$out/$run_list" || true)"
((n > 0)) || { echo "campaign.sbatch: no cells to run in $out/$run_list" >&2; exit 2; }

# shellcheck disable=SC2086
array="$(sbatch --parsable $extra --array=0-$((n - 1)) --output="$out/logs/%A_%a.log" \
  --export=ALL,QUADVIO_CAMPAIGN_STEP=cell,QUADVIO_CAMPAIGN_DIR="$out",QUADVIO_CAMPAIGN_LIST="$run_list" \
  "$root/scripts/campaign.sbatch")"
array="${array%%;*}"
# shellcheck disable=SC2086
merge="$(sbatch --parsable $extra --job-name=quadvio-merge --dependency=afterok:"$array" \
  --kill-on-invalid-dep=yes --output="$out/logs/merge_%j.log" \
  --export=ALL,QUADVIO_CAMPAIGN_STEP=merge,QUADVIO_CAMPAIGN_DIR="$out" "$root/scripts/campaign.sbatch")"
merge="${merge%%;*}"
echo "campaign.sbatch: $n cell(s) of $out/$run_list: array job $array, merge job $merge (afterok:$array)"
echo "$array $merge" > "$out/jobs.txt"
