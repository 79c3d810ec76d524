#!/usr/bin/env bash
# The code checks catch what docs/style.md says they catch, and pass what it allows:
#  - tools/lint/lint.sh format fails on a file that differs from .clang-format and passes the
#    same code once clang-format wrote it;
#  - .clang-tidy flags a CamelCase function, a snake_case type, a constant without k, a private
#    member without _, and accepts frame and unit names (T_root_hand, load_Nm, current_mA,
#    kWorkspace_m) that the naming rule allows.
# Usage: test_lint_config.sh SOURCE_DIR WORK_DIR (WORK_DIR inside SOURCE_DIR, so .clang-tidy applies)
set -euo pipefail
src=$1
work=$2
rm -rf "$work" && mkdir -p "$work"
lint="$src/tools/lint/lint.sh"
fail() { echo "FAIL: $*" >&2; exit 1; }

# Format.
printf 'int  f( int a ){return a+1;}\n' >"$work/bad_format.cpp"
if "$lint" format "$work/bad_format.cpp" >"$work/format.out" 2>&1; then
  cat "$work/format.out"; fail "lint.sh format accepted a misformatted file"
fi
grep -q "bad_format.cpp" "$work/format.out" || fail "the format finding does not name the file"
cp "$work/bad_format.cpp" "$work/good_format.cpp"
clang-format-22 --style="file:$src/.clang-format" -i "$work/good_format.cpp"
grep -q "return a + 1;" "$work/good_format.cpp" || fail "clang-format did not apply the style"
"$lint" format "$work/good_format.cpp" >/dev/null || fail "lint.sh format refused a formatted file"

# Naming.
cat >"$work/naming.cpp" <<'CPP'
namespace demo {
struct bad_type {};                       // expected: struct case
int BadFunction() { return 1; }           // expected: function case
constexpr int badConstant = 3;            // expected: constexpr variable (prefix k)
class Holder {
 public:
  int value() const { return count; }
 private:
  int count = 0;                          // expected: private member suffix _
};
// Allowed by docs/style.md "Names":
struct Transform {};
Transform T_root_hand() { return {}; }
double load_Nm() { return 0.0; }
double current_mA() { return 0.0; }
constexpr double kWorkspace_m = 2.0;
constexpr int kCycles = 1;
class Good {
 public:
  double F_hand() const { return force_N_; }
 private:
  double force_N_ = 0.0;
};
}  // namespace demo
CPP
clang-tidy-22 --config-file="$src/.clang-tidy" --quiet "$work/naming.cpp" -- -std=c++20 >"$work/tidy.out" 2>&1 || true
for name in bad_type BadFunction badConstant count; do
  grep -q "'$name'" "$work/tidy.out" || { cat "$work/tidy.out"; fail "clang-tidy did not flag '$name'"; }
done
for name in T_root_hand load_Nm current_mA kWorkspace_m kCycles F_hand force_N_ Transform Good; do
  if grep -q "'$name'" "$work/tidy.out"; then cat "$work/tidy.out"; fail "clang-tidy flagged '$name', which docs/style.md allows"; fi
done
echo "lint config: format and naming checks behave as documented"
