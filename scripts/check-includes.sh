#!/usr/bin/env bash
# make test, first step: each third-party library is included only in the files that
# docs/architecture.md allows. The rules are read from that document's table "Where each
# library is included" (library | headers | files), so the document and this check cannot
# drift apart: a row is the rule. A header that matches no row (the C library, POSIX,
# Linux, the project's own headers) is free.
#
# Prints every violation as FILE:LINE with the rule it breaks, and every stale row (a file
# that is listed but missing, or listed but no longer including the library), then exits 1
# if there was any. Run from anywhere: bash scripts/check-includes.sh
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"

doc=docs/architecture.md
section='## Where each library is included'
dirs=(common assess protocol record server client sim tests)
rule_ref="($doc, \"${section#\#\# }\")"

if [ ! -f "$doc" ]; then
    echo "check-includes: $doc not found" >&2
    exit 1
fi

# The table's rows: from the section's heading to the next heading, the lines that start
# with '|' and whose headers cell holds a backticked pattern (not the header, not ---).
names=() pats=() files=()
# shellcheck disable=SC2016 # the backticks are Markdown's, matched literally
while IFS='|' read -r _ lib hdrs allowed _; do
    case "$hdrs" in *'`'*) ;; *) continue ;; esac
    lib=$(echo "$lib" | sed 's/^ *//; s/ *$//')
    names+=("$lib")
    pats+=("$(grep -o '`[^`]*`' <<<"$hdrs" | tr -d '`' | tr '\n' ' ')")
    files+=("$(grep -o '`[^`]*`' <<<"$allowed" | tr -d '`' | tr '\n' ' ')")
done < <(awk -v s="$section" '$0 == s { on = 1; next } on && /^#/ { exit } on && /^\|/' "$doc")

if [ ${#names[@]} -eq 0 ]; then
    echo "check-includes: no table under \"$section\" in $doc" >&2
    exit 1
fi

# Patterns such as enet/*.h are matched with [[ == ]], never expanded as file names.
set -f
errors=0 checked=0
declare -A used=()

allowed_in() { # allowed_in FILE ROW: 0 if the row lists FILE or a folder (ending /) above it
    local f=$1 entry
    for entry in ${files[$2]}; do
        if [ "$f" = "$entry" ] || { [ "${entry%/}" != "$entry" ] && [ "${f#"$entry"}" != "$f" ]; }; then
            return 0
        fi
    done
    return 1
}

include_re='[<"]([^>"]*)[>"]'
while IFS= read -r hit; do
    file=${hit%%:*}
    rest=${hit#*:}
    line=${rest%%:*}
    text=${rest#*:}
    # The name between the first < or " and the next > or " (bash's own regex: a sed per
    # line made this script take 30 s of make test on a busy machine).
    header=$text
    if [[ $text =~ $include_re ]]; then
        header=${BASH_REMATCH[1]}
    fi
    for i in "${!names[@]}"; do
        matched=0
        for p in ${pats[$i]}; do
            # shellcheck disable=SC2053 # $p is a pattern on purpose
            if [[ $header == $p ]]; then
                matched=1
                break
            fi
        done
        [ $matched -eq 1 ] || continue
        checked=$((checked + 1))
        if allowed_in "$file" "$i"; then
            used["$i|$file"]=1
        else
            list=${files[$i]% }
            list=${list// /, }
            echo "$file:$line: #include <$header>: ${names[$i]} may be included only in $list $rule_ref"
            errors=$((errors + 1))
        fi
    done
done < <(grep -rnE '^[[:space:]]*#[[:space:]]*include[[:space:]]*[<"]' "${dirs[@]}" \
             --include='*.c' --include='*.h' | sort -t: -k1,1 -k2,2n)

# Stale rows: the table must say where each library is included now, not where it was.
for i in "${!names[@]}"; do
    for entry in ${files[$i]}; do
        if [ "${entry%/}" != "$entry" ]; then
            [ -d "$entry" ] || { echo "$doc: ${names[$i]}: folder $entry does not exist"; errors=$((errors + 1)); }
        elif [ ! -f "$entry" ]; then
            echo "$doc: ${names[$i]}: $entry is listed but does not exist"
            errors=$((errors + 1))
        elif [ -z "${used["$i|$entry"]:-}" ]; then
            echo "$doc: ${names[$i]}: $entry is listed but includes none of ${pats[$i]% }"
            errors=$((errors + 1))
        fi
    done
done

if [ $errors -gt 0 ]; then
    echo "check-includes: $errors problem(s); fix the include or the table $rule_ref"
    exit 1
fi
echo "check-includes: ${#names[@]} libraries, $checked third-party includes in ${dirs[*]}, all where $doc allows"
