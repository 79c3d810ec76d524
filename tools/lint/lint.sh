#!/usr/bin/env bash
# The code checks `make test` runs before the test suite (docs/style.md):
#   tools/lint/lint.sh format [FILE..] clang-format-22 --dry-run -Werror on every non-test source
#                                      (or on the files given)
#   tools/lint/lint.sh tidy BUILD_DIR  clang-tidy-22 (.clang-tidy) on every non-test translation
#                                      unit of BUILD_DIR/compile_commands.json; warnings are errors
#   tools/lint/lint.sh fix-format      rewrites the same files in place
#   tools/lint/lint.sh includes        tests include public headers only: no tests/ file includes
#                                      a header that lives in a src/ folder of a component, and no
#                                      tests/ CMakeLists.txt adds a src/ folder to a search path
# Non-test sources: C/C++ files under daemon/ rt/ shm/ plugins/ tools/ (tests/ and generated
# files in the build tree are not checked). Exit 0 clean, 1 findings, 2 usage or missing tool.
set -euo pipefail
cd "$(dirname "$0")/../.."

CLANG_FORMAT=${CLANG_FORMAT:-clang-format-22}
CLANG_TIDY=${CLANG_TIDY:-clang-tidy-22}
JOBS=${JOBS:-$(nproc)}
SOURCE_DIRS=(daemon rt shm plugins tools)

need() {
  if ! command -v "$1" >/dev/null 2>&1; then
    echo "lint: $1 not found (Debian package: ${1%-*}-${1##*-}; make deps installs it)" >&2
    exit 2
  fi
}

sources() {
  find "${SOURCE_DIRS[@]}" -type f \( -name '*.cpp' -o -name '*.hpp' -o -name '*.h' -o -name '*.c' \) | LC_ALL=C sort
}

case "${1:-}" in
  format)
    need "$CLANG_FORMAT"
    shift
    if [ "$#" -gt 0 ]; then files=("$@"); else mapfile -t files < <(sources); fi
    if ! "$CLANG_FORMAT" --style="file:$(pwd -P)/.clang-format" --dry-run -Werror "${files[@]}"; then
      echo "lint: format: the files above differ from .clang-format; fix with: tools/lint/lint.sh fix-format" >&2
      exit 1
    fi
    echo "lint: format: ${#files[@]} files clean"
    ;;
  fix-format)
    need "$CLANG_FORMAT"
    mapfile -t files < <(sources)
    "$CLANG_FORMAT" --style="file:$(pwd -P)/.clang-format" -i "${files[@]}"
    ;;
  tidy)
    build=${2:?usage: tools/lint/lint.sh tidy BUILD_DIR}
    need "$CLANG_TIDY"
    db="$build/compile_commands.json"
    [ -f "$db" ] || { echo "lint: tidy: $db not found (configure with CMake first)" >&2; exit 2; }
    root=$(pwd -P)
    mapfile -t units < <(python3 - "$db" "$root" "${SOURCE_DIRS[@]}" <<'PY'
import json, os, sys
db, root, dirs = sys.argv[1], sys.argv[2], sys.argv[3:]
seen = set()
for e in json.load(open(db)):
    f = os.path.realpath(os.path.join(e["directory"], e["file"]))
    rel = os.path.relpath(f, root)
    if rel.split(os.sep)[0] in dirs and f not in seen:
        seen.add(f)
        print(f)
PY
)
    [ "${#units[@]}" -gt 0 ] || { echo "lint: tidy: no non-test translation units in $db" >&2; exit 2; }
    log=$(mktemp)
    trap 'rm -f "$log"' EXIT
    status=0
    printf '%s\n' "${units[@]}" | xargs -P "$JOBS" -n 1 "$CLANG_TIDY" -p "$build" --quiet --warnings-as-errors='*' \
      --extra-arg=-Wno-unknown-warning-option \
      >"$log" 2>&1 || status=1
    if [ "$status" -ne 0 ]; then
      grep -E 'warning:|error:' -A3 "$log" >&2 || cat "$log" >&2
      echo "lint: tidy: findings above (.clang-tidy)" >&2
      exit 1
    fi
    echo "lint: tidy: ${#units[@]} translation units clean"
    ;;
  includes)
    python3 - "${SOURCE_DIRS[@]}" <<'PY'
import os, re, sys
dirs = sys.argv[1:]
private = {}  # header file name -> its path, for headers that live in a src/ folder
public = set()
for d in dirs:
    for root, _, files in os.walk(d):
        for f in files:
            if f.endswith((".h", ".hpp")):
                path = os.path.join(root, f)
                if re.search(r"(^|/)src(/|$)", root):
                    private.setdefault(f, path)
                else:
                    public.add(f)
tests_headers = {f for _, _, fs in os.walk("tests") for f in fs if f.endswith((".h", ".hpp"))}
findings = []
for root, _, files in os.walk("tests"):
    for f in files:
        path = os.path.join(root, f)
        if f.endswith((".cpp", ".hpp", ".h", ".c")):
            for n, line in enumerate(open(path, errors="replace"), 1):
                m = re.match(r'\s*#\s*include\s+"([^"]+)"', line)
                if not m:
                    continue
                name = os.path.basename(m.group(1))
                if name in private and name not in public and name not in tests_headers:
                    findings.append(f"{path}:{n}: includes {m.group(1)}, a private header ({private[name]})")
        elif f == "CMakeLists.txt":
            for n, line in enumerate(open(path, errors="replace"), 1):
                if "include_directories" in line and re.search(r"/src\b|_SRC\}", line):
                    findings.append(f"{path}:{n}: adds a src/ folder to a test's include path")
for x in findings:
    print(x, file=sys.stderr)
if findings:
    print(f"lint: includes: {len(findings)} findings (tests include public headers only, docs/style.md)", file=sys.stderr)
    sys.exit(1)
print("lint: includes: tests include public headers only")
PY
    ;;
  *)
    sed -n '2,11p' "$0" >&2
    exit 2
    ;;
esac
