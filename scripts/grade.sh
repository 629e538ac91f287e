#!/usr/bin/env bash
# Grade assignment N for every student folder under SUBMISSIONS, with the handout's own
# commands (docs/assignments/N-*.md): its "Make the reference" block makes the reference
# in a temporary directory, its "Grade" block is run once per student with the
# handout's `submission/` replaced by the student's folder. Prints a table.
#
#   scripts/grade.sh 2 submissions/        # submissions/alice/a2.jsonl, submissions/bob/…
#
# TRACER names the binary (default: target/release/tracer, built if missing).
set -euo pipefail
if [[ $# -ne 2 ]]; then
    echo "usage: scripts/grade.sh N SUBMISSIONS" >&2
    exit 2
fi
n=$1
submissions=$(cd "$2" && pwd)
root=$(cd "$(dirname "$0")/.." && pwd)
handout=$(ls "$root"/docs/assignments/"$n"-*.md 2>/dev/null | head -1 || true)
if [[ -z "$handout" ]]; then
    echo "error: no handout docs/assignments/$n-*.md" >&2
    exit 2
fi
bin=${TRACER:-$root/target/release/tracer}
if [[ ! -x "$bin" && -z "${TRACER:-}" ]]; then
    (cd "$root" && cargo build --release --quiet)
fi
# Absolute: the script changes directory below.
case $bin in
    /*) ;;
    */*) bin=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin") ;;
    *) bin=$(command -v "$bin") ;;
esac
tracer() { "$bin" "$@"; }

# The first ```sh block after a heading, its commands only.
block() {
    awk -v h="## $1" '$0 == h {s = 1; next} s && /^```sh/ {f = 1; next}
        f && /^```/ {exit} f && !/^#/ && NF {print}' "$handout"
}

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
ln -s "$root/scenes" "$work/scenes"
cd "$work"
while read -r cmd; do
    if ! eval "$cmd" >/dev/null 2>"$work/reference.log"; then
        echo "error: making the reference failed: $cmd" >&2
        cat "$work/reference.log" >&2
        exit 2
    fi
done < <(block "Make the reference")
grade=$(block "Grade" | head -1)
# The grading command as words, without `tracer`; a student's folder is never run as
# shell code (its name may hold anything).
read -ra words <<< "$grade"

printf '%-16s %-6s %s\n' student result summary
status=0
shopt -s nullglob
for dir in "$submissions"/*/; do
    student=$(basename "$dir")
    args=()
    for w in "${words[@]:1}"; do
        if [[ $w == submission/* ]]; then
            f="$dir${w#submission/}"
            # A PNG where the handout names a PPM, or the other way round.
            if [[ ! -e $f ]]; then
                for alt in "${f%.*}.png" "${f%.*}.ppm"; do
                    if [[ -e $alt ]]; then f=$alt; break; fi
                done
            fi
            args+=("$f")
        else
            args+=("$w")
        fi
    done
    set +e
    out=$("$bin" "${args[@]}" 2>&1)
    code=$?
    set -e
    case $code in
        0) result=pass; summary=$(printf '%s\n' "$out" | head -1 | sed 's/.* — //') ;;
        1) result=FAIL; summary=$(printf '%s\n' "$out" | sed -n '2p'); status=1 ;;
        *) result=ERROR; summary=$(printf '%s\n' "$out" | head -1); status=1 ;;
    esac
    printf '%-16s %-6s %s\n' "$student" "$result" "$summary"
done
exit $status
