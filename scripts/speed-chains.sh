#!/usr/bin/env bash
# Issue 24's chain pairs in one sitting (docs/speed.md, "Threads inside a stage"): each chain
# of pipelines/speed-chain.yaml alone, from an empty cache, with one thread per stage and with
# idle cores lent, `-j 2`; with a second binary, the two alternate chain by chain, so that the
# VM's drift from minute to minute falls on both. Prints each run's wall seconds and whether
# every output file (manifests aside) has the same bytes in all runs of a chain.
#
#   scripts/speed-chains.sh NEW [OLD] [CHAIN...]     CHAIN: po-arl (default), po-ddqn, lf-arl
#
# Run it on an otherwise idle machine; copy the binaries out of the target folder first
# (a build during the run would slow it). Caches go to ${TMPDIR:-/tmp}/speed-chains.
set -euo pipefail
cd "$(dirname "$0")/.."
new=${1:?usage: scripts/speed-chains.sh NEW [OLD] [CHAIN...]}; shift
old=""
if [[ $# -gt 0 && -x $1 ]]; then old=$1; shift; fi
chains=("$@"); [[ ${#chains[@]} -gt 0 ]] || chains=(po-arl)
work=${TMPDIR:-/tmp}/speed-chains
rm -rf "$work"; mkdir -p "$work"

overrides() {
    case $1 in
        po-arl) ;;
        po-ddqn) echo 'methods={ddqn-er: {kind: ddqn, params: {replay: er, M: 50000}}}' ;;
        lf-arl) echo 'benchmarks=[lf]' ;;
        *) echo "unknown chain '$1' (po-arl, po-ddqn, lf-arl)" >&2; exit 2 ;;
    esac
}

# one CHAIN BUILD-NAME BINARY MODE: runs it, prints its seconds, keeps its digests.
one() {
    local chain=$1 name=$2 bin=$3 mode=$4 dir="$work/$1-$2-$4" args=()
    local o; o=$(overrides "$chain")
    [[ -n $o ]] && args+=("$o")
    [[ $mode == one-thread ]] && args+=(--one-thread-per-stage)
    local start; start=$(date +%s.%N)
    "$bin" run pipelines/speed-chain.yaml "${args[@]}" -j 2 --cache "$dir" --reports "$work/reports" > "$dir.log" 2>&1 \
        || { echo "$chain $name $mode: failed, see $dir.log" >&2; exit 1; }
    printf '%-8s %-4s %-11s %8.1f s\n' "$chain" "$name" "$mode" "$(echo "$(date +%s.%N) - $start" | bc)"
    (cd "$dir/objects" && find . -type f ! -name manifest.json -exec sha256sum {} + | awk '{print $1}' | sort) > "$dir.sha"
}

date -u +"start %F %T UTC"
for chain in "${chains[@]}"; do
    for mode in lent one-thread; do
        one "$chain" new "$new" "$mode"
        [[ -n $old ]] && one "$chain" old "$old" "$mode"
    done
    first=$(ls "$work/$chain"-*.sha | head -1)
    same=yes
    for f in "$work/$chain"-*.sha; do cmp -s "$first" "$f" || same=no; done
    echo "$chain: $(wc -l < "$first") output files; identical in every run: $same"
done
date -u +"end %F %T UTC"
