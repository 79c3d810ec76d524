#!/usr/bin/env bash
# The backend SDK end to end (ctest sdk_install_build_run; docs/backends.md):
#  1. `cmake --install` of the build into a temporary prefix puts the ABI header, the CMake
#     package (version = the header's ABI version) and the pkg-config file where documented;
#  2. find_package(telemand 2.0) works, 1.0 and 3.0 are refused (SameMajorVersion);
#  3. examples/minimal_backend builds out of tree against the prefix with CMake (and installs
#     into the prefix's plugin directory) and with pkg-config alone (its Makefile);
#  4. both builds, driven through the installed header (tests/sdk/drive_minimal.c), follow the
#     closed-form solution of q'' = tau - d q';
#  5. the installed daemon runs the example in lockstep for 2 s: by path, and by name from the
#     prefix's plugin directory; exit 0, both arms end holding, no fault, 2000 cycles each;
#  6. the installed telemand-backend-check passes the example (conformance), passes sim_ode's
#     F_ext sign with a 1.5 kg held object, and fails a wrapper that negates F_ext_root/tau_ext.
# Usage: test_sdk.sh SOURCE_DIR BINARY_DIR CMAKE NEGATE_PLUGIN
set -euo pipefail
src=$1 bin=$2 cmake=$3 negate=$4
tmp=$(mktemp -d /tmp/telemand_sdk_XXXXXX)
trap 'rm -rf "$tmp"' EXIT
prefix=$tmp/prefix
fail() { echo "FAIL: $*" >&2; exit 1; }
pass() { echo "PASS: $*"; }

# The ABI version, read from the header by this test (not from the build's variables).
hdr=$src/plugins/include/telemand/plugins/backend_abi.h
major=$(sed -n 's/^#define TM_BACKEND_ABI_VERSION \([0-9]*\)u.*/\1/p' "$hdr")
minor=$(sed -n 's/^#define TM_BACKEND_ABI_VERSION_MINOR \([0-9]*\)u.*/\1/p' "$hdr")
[ -n "$major" ] && [ -n "$minor" ] || fail "no ABI version in $hdr"
echo "ABI version in backend_abi.h: $major.$minor"

# 1. Install.
"$cmake" --install "$bin" --prefix "$prefix" > "$tmp/install.log" 2>&1 || { cat "$tmp/install.log"; fail "cmake --install"; }
cmp "$hdr" "$prefix/include/telemand/plugins/backend_abi.h" || fail "installed header differs from the source"
cfgdir=$(dirname "$(find "$prefix" -name telemandConfig.cmake -path '*/cmake/telemand/*' | head -1)")
[ -f "$cfgdir/telemandConfig.cmake" ] && [ -f "$cfgdir/telemandConfigVersion.cmake" ] || fail "no CMake package under $prefix"
pcdir=$(dirname "$(find "$prefix" -name telemand-backend.pc | head -1)")
[ -f "$pcdir/telemand-backend.pc" ] || fail "no telemand-backend.pc under $prefix"
[ -x "$prefix/bin/telemand" ] && [ -x "$prefix/bin/telemand-backend-check" ] || fail "daemon or check tool not installed"
pass "installed: header, $cfgdir/telemandConfig{,Version}.cmake, $pcdir/telemand-backend.pc, bin/telemand-backend-check"

# 2. Package version: SameMajorVersion.
probe() {  # probe VERSION -> exit status of configuring a project asking for it
  mkdir -p "$tmp/probe_$1"
  cat > "$tmp/probe_$1/CMakeLists.txt" <<EOF
cmake_minimum_required(VERSION 3.16)
project(probe LANGUAGES C)
find_package(telemand $1 REQUIRED)
if(NOT TARGET telemand::backend_abi)
  message(FATAL_ERROR "no telemand::backend_abi")
endif()
telemand_plugin_file_name(foo f)
file(WRITE \${CMAKE_BINARY_DIR}/vars.txt "\${telemand_VERSION}|\${TELEMAND_PLUGIN_DIR}|\${TELEMAND_PLUGIN_INSTALL_DIR}|\${f}")
EOF
  "$cmake" -S "$tmp/probe_$1" -B "$tmp/probe_$1/b" -DCMAKE_PREFIX_PATH="$prefix" > "$tmp/probe_$1.log" 2>&1
}
probe "$major.0" || { cat "$tmp/probe_$major.0.log"; fail "find_package(telemand $major.0)"; }
IFS="|" read -r pver pdir prel pfile < "$tmp/probe_$major.0/b/vars.txt" || true  # no trailing newline
[ "$pver" = "$major.$minor" ] || fail "package version $pver, expected $major.$minor"
[ "$pdir" = "$prefix/lib/telemand/plugins" ] || fail "TELEMAND_PLUGIN_DIR $pdir, expected $prefix/lib/telemand/plugins"
[ "$prel" = "lib/telemand/plugins" ] || fail "TELEMAND_PLUGIN_INSTALL_DIR $prel"
[ "$pfile" = "libtelemand_foo.so" ] || fail "telemand_plugin_file_name gives $pfile"
pass "find_package(telemand $major.0): version $pver, plugin dir $pdir, file name $pfile"
for v in "$((major - 1)).0" "$((major + 1)).0"; do
  if probe "$v"; then fail "find_package(telemand $v) accepted a $major.$minor package"; fi
  grep -q "compatible with requested version \"$v\"" "$tmp/probe_$v.log" || { cat "$tmp/probe_$v.log"; fail "find_package($v): no version message"; }
done
pass "find_package(telemand $((major - 1)).0) and ($((major + 1)).0) refused"

# 3a. CMake build of the example, out of tree, installed into the prefix's plugin directory.
ex=$src/examples/minimal_backend
"$cmake" -S "$ex" -B "$tmp/ex" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_INSTALL_PREFIX="$prefix" \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo > "$tmp/ex.log" 2>&1 || { cat "$tmp/ex.log"; fail "configure example"; }
"$cmake" --build "$tmp/ex" >> "$tmp/ex.log" 2>&1 || { cat "$tmp/ex.log"; fail "build example"; }
"$cmake" --install "$tmp/ex" >> "$tmp/ex.log" 2>&1 || { cat "$tmp/ex.log"; fail "install example"; }
so_cmake=$tmp/ex/libtelemand_minimal.so
[ -f "$so_cmake" ] && [ -f "$prefix/lib/telemand/plugins/libtelemand_minimal.so" ] || fail "example not built/installed"
exported=$(nm -D --defined-only "$so_cmake" | awk '$2 == "T" {print $3}' | sort | tr '\n' ' ')
[ "$exported" = "telemand_backend_entry " ] || fail "example exports [$exported], expected only telemand_backend_entry"
pass "example built with find_package(telemand), installed to $prefix/lib/telemand/plugins, exports only the entry point"

# 3b. pkg-config build.
export PKG_CONFIG_PATH=$pcdir
[ "$(pkg-config --modversion telemand-backend)" = "$major.$minor" ] || fail "pkg-config version $(pkg-config --modversion telemand-backend)"
[ "$(pkg-config --variable=plugindir telemand-backend)" = "$prefix/lib/telemand/plugins" ] || fail "pkg-config plugindir"
[ "$(pkg-config --cflags telemand-backend | sed 's/ *$//')" = "-I$prefix/include" ] || fail "pkg-config cflags $(pkg-config --cflags telemand-backend)"
so_pc=$tmp/pc/libtelemand_minimal.so
mkdir -p "$tmp/pc"
make -s -C "$ex" OUT="$so_pc" > "$tmp/pc.log" 2>&1 || { cat "$tmp/pc.log"; fail "pkg-config build (examples/minimal_backend/Makefile)"; }
pass "example built with pkg-config telemand-backend $major.$minor alone"

# 4. Both builds against the closed form.
cc -std=c99 -Wall -Wextra -Wpedantic -Werror -I"$prefix/include" -o "$tmp/drive" "$src/tests/sdk/drive_minimal.c" -ldl -lm
for so in "$so_cmake" "$so_pc"; do
  "$tmp/drive" "$so" > "$tmp/drive.log" 2>&1 || { cat "$tmp/drive.log"; fail "drive_minimal $so"; }
  grep -E "worst|^OK" "$tmp/drive.log"
done
pass "both builds follow q'' = tau - d q' (drive_minimal)"

# 5. The installed daemon runs the example (one arm pair, the slots it lacks absent).
write_config() {  # write_config FILE PLUGIN
  cat > "$1" <<EOF
instance: sdk_test_$$
clock: lockstep
seed: 1
mode: exo-ff
backend:
  plugin: $2
operator:                # model-based terms assume the URDF's dynamics, not unit inertias: off
  predictive_model: {enabled: false}
  force_difference: {enabled: false}
arms:
  operator_right:
    side: operator
    urdf: $src/config/urdf/operator_station.urdf
    root_link: operator_station
    base_link: right_panda_link0
    tip_link: right_palm
    ft_link: right_ft_sensor
    q_initial: [-0.918537, -0.811334, -0.470785, -2.272879, 2.002303, 2.001933, -0.906146]
    q_null: [-0.898537, -0.811334, -0.470785, -2.272879, 2.002303, 2.001933, -0.906146]
  avatar_right:
    side: avatar
    urdf: $src/config/urdf/avatar.urdf
    root_link: avatar_torso
    base_link: right_panda_link0
    tip_link: right_palm
    ft_link: right_ft_sensor
    q_initial: [-1.703111, -0.590478, 0.428922, -2.762773, 2.411194, 1.614012, -0.588355]
    q_null: [-1.703111, -0.590478, 0.428922, -2.762773, 2.411194, 1.614012, -0.588355]
EOF
}
check_report() {  # check_report REPORT LABEL
  python3 - "$1" "$2" <<'EOF'
import json, sys
r = json.load(open(sys.argv[1]))
label = sys.argv[2]
bad = []
if r.get("backend") != "minimal": bad.append("backend %r" % r.get("backend"))
if r.get("stop_reason") != "duration reached": bad.append("stop_reason %r" % r.get("stop_reason"))
arms = r.get("arms", {})
if sorted(arms) != ["avatar_right", "operator_right"]: bad.append("arms %s" % sorted(arms))
for name, a in sorted(arms.items()):
    # 2 s of 1 ms cycles, then the 300 ms safe hold
    print("  %s %s: state %s, cycles %d, fault_latched %s, degraded_cycles %d" % (
        label, name, a.get("state"), a.get("cycles", -1), a.get("fault_latched"), a.get("degraded_cycles", -1)))
    if a.get("state") != "holding": bad.append("%s state %r" % (name, a.get("state")))
    if a.get("fault_latched") is not False: bad.append("%s fault_latched" % name)
    if a.get("degraded_cycles") != 0: bad.append("%s degraded_cycles %r" % (name, a.get("degraded_cycles")))
    if not 2300 <= a.get("cycles", 0) <= 2301: bad.append("%s cycles %r (expected 2300)" % (name, a.get("cycles")))
if bad:
    print("report %s: %s" % (label, "; ".join(bad)))
    sys.exit(1)
EOF
}
write_config "$tmp/by_path.yaml" "$so_pc"
write_config "$tmp/by_name.yaml" minimal
for run in by_path by_name; do
  out=$(env -u TELEMAND_PLUGIN_PATH "$prefix/bin/telemand" --config "$tmp/$run.yaml" --clock lockstep --duration 2 \
        --report "$tmp/$run.json" 2>&1) || { echo "$out"; fail "telemand ($run) exited $?"; }
  check_report "$tmp/$run.json" "$run" || { echo "$out"; fail "report ($run)"; }
done
pass "installed telemand ran the example 2 s in lockstep, by path and by name from the prefix"
# Its check_options through the daemon: --check-config accepts the file, and refuses options at
# the options node's file:line:col (the daemon's prefix) with the example's own text.
env -u TELEMAND_PLUGIN_PATH "$prefix/bin/telemand" --config "$tmp/by_name.yaml" --check-config > "$tmp/cc.log" 2>&1 ||
  { cat "$tmp/cc.log"; fail "--check-config of the example's configuration"; }
sed -e "s|^  plugin: minimal$|  plugin: minimal\n  options: {damping: 3}|" "$tmp/by_name.yaml" > "$tmp/bad.yaml"
set +e
out=$(env -u TELEMAND_PLUGIN_PATH "$prefix/bin/telemand" --config "$tmp/bad.yaml" --check-config 2>&1)
code=$?
set -e
grep -q "$tmp/bad.yaml:7:12: backend.options: expected no options (the minimal backend has none), found \"{damping: 3}\"" <<<"$out" &&
  [ "$code" = 2 ] || { echo "exit $code: $out"; fail "--check-config with options for the example"; }
echo "  $(echo "$out" | grep -m1 'expected no options')"
pass "telemand --check-config runs the example's check_options: options refused at file:line:col"

# 6. The conformance and sign checks.
chk=$prefix/bin/telemand-backend-check
out=$(env -u TELEMAND_PLUGIN_PATH "$chk" --config "$tmp/by_name.yaml" conformance 2>&1) || { echo "$out"; fail "conformance on the example"; }
echo "$out" | grep -E "^(FAIL|OK)"
grep -q "avatar_right arm: 2000 calls, values valid" <<<"$out" || { echo "$out"; fail "conformance: not 2000 arm calls (1000 reads, 1000 writes)"; }
pass "telemand-backend-check conformance passes the example"

# Bad input: the configuration's error at file:line:col and key (the daemon's reader), a missing
# --hang-kg; both exit 2.
printf 'instance: x\nclokc: lockstep\n' > "$tmp/typo.yaml"
set +e
out=$("$chk" --config "$tmp/typo.yaml" conformance 2>&1); code=$?
out2=$("$chk" --config "$tmp/by_name.yaml" sign 2>&1); code2=$?
set -e
[ "$code" = 2 ] && grep -q "$tmp/typo.yaml:2:1: clokc: unknown key; did you mean 'clock'?" <<<"$out" ||
  { echo "exit $code: $out"; fail "telemand-backend-check on a misspelt key"; }
[ "$code2" = 2 ] && grep -q "sign: --hang-kg M (the hanging mass in kg) is required" <<<"$out2" ||
  { echo "exit $code2: $out2"; fail "telemand-backend-check sign without --hang-kg"; }
pass "telemand-backend-check: a misspelt key at file:line:col, sign without --hang-kg: exit 2"

# sim_ode with the shipped configuration (4 arms: every slot kind) passes; the wrapper breaking
# the arm state fails, naming the value.
out=$("$chk" --config "$src/config/telemand.yaml" conformance 2>&1) || { echo "$out"; fail "conformance on sim_ode"; }
echo "$out" | grep -E "^(FAIL|OK)"
for k in operator_left:arm operator_left:ft_sensor operator_left:glove operator_left:tracker avatar_right:hand; do
  grep -q "^PASS  ${k%%:*} ${k#*:}: [0-9]* calls, values valid" <<<"$out" || { echo "$out"; fail "conformance on sim_ode: no $k"; }
done
pass "telemand-backend-check conformance passes sim_ode (arm, ft_sensor, hand, glove, tracker)"
for mode in wrong_size:"n_joints 8 (expected 7, the URDF chain's)" nan:"a value is not finite"; do
  set +e
  out=$(TM_WRAP_BREAK=${mode%%:*} "$chk" --config "$src/config/telemand.yaml" --plugin "$negate" conformance 2>&1)
  code=$?
  set -e
  [ "$code" = 1 ] || { echo "$out"; fail "conformance on a backend with ${mode%%:*} exited $code, expected 1"; }
  grep -q "^FAIL  avatar_left arm: 1000 calls, values valid -- 1000 bad, first: ${mode#*:}" <<<"$out" ||
    { echo "$out"; fail "conformance (${mode%%:*}): no FAIL line naming it"; }
  echo "$out" | grep -m1 "^FAIL  avatar_left arm"
done
pass "telemand-backend-check conformance fails a backend with a wrong n_joints / a NaN (exit 1)"

# sim_ode with a 1.5 kg object held by avatar_right: F_ext_root[2] = -1.5 * 9.81 = -14.7 N.
sed -e "s|^  plugin: .*|  plugin: sim_ode\n  options:\n    avatar_world:\n      held_object: {enabled: true, mass_kg: 1.5, arm: avatar_right}|" \
  "$tmp/by_name.yaml" > "$tmp/sim.yaml"
out=$("$chk" --config "$tmp/sim.yaml" --arm avatar_right --hang-kg 1.5 sign 2>&1) || { echo "$out"; fail "sign on sim_ode"; }
echo "$out" | grep -E "expected:|measured:|along|PASS  (F_ext|tau_ext)"
pass "telemand-backend-check sign passes sim_ode"
set +e
out=$("$chk" --config "$tmp/sim.yaml" --plugin "$negate" --arm avatar_right --hang-kg 1.5 sign 2>&1)
code=$?
set -e
echo "$out" | grep -E "measured:|FAIL"
[ "$code" = 1 ] || { echo "$out"; fail "sign on the negating wrapper exited $code, expected 1"; }
grep -q "F_ext_root sign REVERSED" <<<"$out" || { echo "$out"; fail "no REVERSED verdict"; }
pass "telemand-backend-check sign fails the negated backend (exit 1, REVERSED)"
echo "sdk test: all passed"
