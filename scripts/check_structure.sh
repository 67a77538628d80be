#!/usr/bin/env bash
# Structure checks any reader can rerun (docs/design.md). Fails (exit 1, the lines listed) on
# numbered development history in the code, tests, scripts and docs ("session 14", "issue 7": what the
# code does now belongs there, how it came to be in the git log). Lists, without failing, the
# source files over 500 lines whose opening comment does not say why they are one unit
# ("one unit:" in their first 10 lines): the files still to split.
set -uo pipefail
cd "$(dirname "$0")/.."
status=0
history=$(grep -rnE "\b([Ss]ession|[Ss]essions|[Ii]ssue|[Ss]top) [0-9]+" include src apps tests scripts docs python examples README.md pyproject.toml .ci \
  --include='*.hpp' --include='*.cpp' --include='*.h' --include='*.md' --include='*.py' --include='*.pyi' --include='*.sh' --include='*.toml' --include='run' \
  --exclude=check_structure.sh)
if [ -n "$history" ]; then
  echo "numbered development history (say what the code does now; history is the git log's):"
  echo "$history"
  status=1
fi
for f in $(find include src apps -name '*.hpp' -o -name '*.cpp' | sort); do
  lines=$(wc -l < "$f")
  if [ "$lines" -gt 500 ] && ! head -n 10 "$f" | grep -q "one unit:"; then
    echo "still to split: $f ($lines lines, no 'one unit:' reason in its opening comment)"
  fi
done
[ $status -eq 0 ] && echo "no numbered development history"
exit $status
