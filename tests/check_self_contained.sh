#!/usr/bin/env bash
# The repository is self-contained: nothing in it refers to files outside it (the design notes
# and paper digests the project started from are not part of a clone; docs/papers.md is).
set -euo pipefail
root="${1:-$(dirname "$0")/..}"
cd "$root"
# Built from pieces so that this file does not match itself.
pattern="share""d/\|DESI""GN\.md\|SEE""DS\.md"
if hits=$(git ls-files -z 2>/dev/null | xargs -0 grep -n "$pattern" 2>/dev/null); then
  echo "$hits"
  echo "self-contained: FAIL (references to files outside the repository above)"
  exit 1
fi
echo "self-contained: PASS"
