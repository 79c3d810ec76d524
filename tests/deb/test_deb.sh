#!/usr/bin/env bash
# The Debian package end to end (ctest deb_package, label "deb"; docs/packaging.md):
#  1. cpack builds the .deb from this build tree into a temporary directory (the tree `make
#     test` has just built: no second build);
#  2. its control fields, conffiles and contents are the ones docs/packaging.md lists (paths
#     written out here by hand), every file belongs to root, the ELF files are stripped and
#     every library they link (readelf NEEDED) comes from a package named in Depends;
#  3. the man pages describe every option and command of the programs' own --help;
#  4. lintian reports no error and no warning;
#  5. apt-get installs it (dpkg -i when apt-get is missing); the `telemand` system group exists;
#     `telemand --check-config /etc/telemand/telemand.yaml` exits 0 and loads the plugin from
#     /usr/lib/telemand/plugins; a 0.5 s lockstep run of that configuration ends with exit 0;
#     pkg-config finds the SDK; the unit is started and stopped where systemd is PID 1;
#  6. purge removes /etc/telemand, the binaries, the plugins and the unit; the group stays.
# Runs as root only (it installs a package on this machine); skipped (exit 77) otherwise.
# Whatever happens, the EXIT trap purges the package, removes the packages apt pulled in for it
# and the group when the test created them. A telemand package found installed at the start is
# taken for the leftover of an earlier run and purged first.
# Usage: test_deb.sh SOURCE_DIR BINARY_DIR CPACK
set -euo pipefail
src=$1 bin=$2 cpack=$3
fail() { echo "FAIL: $*" >&2; exit 1; }
pass() { echo "PASS: $*"; }
skip() { echo "SKIPPED: $*"; exit 77; }

[ "$(id -u)" = 0 ] || skip "not root: installing the package needs root (run the test as root)"
command -v dpkg >/dev/null && command -v dpkg-deb >/dev/null || skip "dpkg/dpkg-deb not available (not a Debian system)"
command -v lintian >/dev/null || fail "lintian missing: make deps installs it (Makefile DEB_PACKAGES)"

tmp=$(mktemp -d /tmp/telemand_deb_XXXXXX)
group_before=no
getent group telemand >/dev/null && group_before=yes
new_packages=""
lock=(-o DPkg::Lock::Timeout=300)

installed() { dpkg-query -W -f='${Status}' telemand 2>/dev/null | grep -q 'install ok installed'; }
present() { dpkg-query -W -f='${Status}' telemand >/dev/null 2>&1 && ! dpkg-query -W -f='${Status}' telemand | grep -q 'not-installed'; }
cleanup() {
  local rc=$?
  set +e
  if [ -d /run/systemd/system ]; then systemctl stop telemand.service >/dev/null 2>&1; fi
  if present; then dpkg --force-all --purge telemand > "$tmp/cleanup_purge.log" 2>&1 || cat "$tmp/cleanup_purge.log"; fi
  if [ -n "$new_packages" ]; then
    # shellcheck disable=SC2086
    DEBIAN_FRONTEND=noninteractive apt-get "${lock[@]}" purge -y -qq $new_packages > "$tmp/cleanup_deps.log" 2>&1 || cat "$tmp/cleanup_deps.log"
  fi
  if [ "$group_before" = no ] && getent group telemand >/dev/null; then groupdel telemand; fi
  rm -rf "$tmp"
  exit $rc
}
trap cleanup EXIT

if present; then
  echo "note: a telemand package is installed ($(dpkg-query -W -f='${Version} ${Status}' telemand)): leftover of an earlier run; purging it first"
  dpkg --force-all --purge telemand > "$tmp/pre_purge.log" 2>&1 || { cat "$tmp/pre_purge.log"; fail "could not purge the installed telemand"; }
fi

# 1. The package, from this build tree.
start=$(date +%s)
(cd "$bin" && "$cpack" --config CPackConfig.cmake -B "$tmp/out") > "$tmp/cpack.log" 2>&1 || { cat "$tmp/cpack.log"; fail "cpack"; }
arch=$(dpkg --print-architecture)
# The version: the top entry of the changelog shipped in the package (Debian policy 5.6.12).
version=$(sed -n '1s/^telemand (\([^)]*\)).*/\1/p' "$src/packaging/deb/changelog")
[ -n "$version" ] || fail "no version in the first line of packaging/deb/changelog"
deb=$tmp/out/telemand_${version}_${arch}.deb
[ -f "$deb" ] || { ls -l "$tmp/out"; fail "cpack did not write $deb"; }
pass "cpack built $(basename "$deb") ($(stat -c %s "$deb") bytes) in $(($(date +%s) - start)) s"

# 2. Control fields.
field() { dpkg-deb -f "$deb" "$1"; }
[ "$(field Package)" = telemand ] || fail "Package: $(field Package)"
[ "$(field Version)" = "$version" ] || fail "Version: $(field Version), changelog says $version"
[ "$(field Architecture)" = "$arch" ] || fail "Architecture: $(field Architecture)"
depends=$(field Depends)
echo "Depends: $depends"
# The package names in Depends, one a line (versions and alternatives' bars dropped).
sed 's/([^)]*)//g; s/[,|]/\n/g' <<< "$depends" | tr -d ' ' | grep -v '^$' > "$tmp/depends"
for p in adduser libc6; do
  grep -qxF "$p" "$tmp/depends" || fail "Depends lacks $p"
done
dpkg-deb --ctrl-tarfile "$deb" | tar -x -C "$tmp" ./conffiles ./postinst ./prerm ./postrm
[ "$(cat "$tmp/conffiles")" = /etc/telemand/telemand.yaml ] || fail "conffiles: $(cat "$tmp/conffiles")"
pass "control: telemand $version $arch, conffiles /etc/telemand/telemand.yaml, maintainer scripts"

dpkg-deb -c "$deb" > "$tmp/contents"
echo "--- contents of $(basename "$deb")"
cat "$tmp/contents"
echo "---"
awk '{print $6}' "$tmp/contents" | sed 's#/$##' > "$tmp/paths"
for f in ./usr/bin/telemand ./usr/bin/telemandctl ./usr/bin/telemand-robot ./usr/bin/telemand-ft-emulator \
  ./usr/bin/telemand-backend-check \
  ./usr/lib/telemand/plugins/libtelemand_sim_ode.so ./usr/lib/telemand/plugins/libtelemand_fault_inject.so \
  ./usr/lib/telemand/plugins/libtelemand_rdt_ft.so ./usr/lib/telemand/plugins/libtelemand_robot_udp.so \
  ./usr/include/telemand/plugins/backend_abi.h ./usr/lib/cmake/telemand/telemandConfig.cmake \
  ./usr/lib/cmake/telemand/telemandConfigVersion.cmake ./usr/lib/cmake/telemand/telemandTargets.cmake \
  ./usr/share/pkgconfig/telemand-backend.pc ./etc/telemand/telemand.yaml ./etc/telemand/urdf ./etc/telemand/scenarios \
  ./usr/share/telemand/urdf/avatar.urdf ./usr/share/telemand/urdf/operator_station.urdf \
  ./usr/share/telemand/scenarios/demo.yaml ./usr/share/telemand/scenarios/reach_press.yaml \
  ./usr/lib/systemd/system/telemand.service \
  ./usr/share/doc/telemand/copyright ./usr/share/doc/telemand/changelog.Debian.gz \
  ./usr/share/lintian/overrides/telemand \
  ./usr/share/doc/telemand/service.md ./usr/share/doc/telemand/packaging.md ./usr/share/doc/telemand/config.md; do
  grep -qxF "$f" "$tmp/paths" || fail "the package lacks $f"
done
for f in ./usr/share/telemand/telemand.yaml ./usr/bin/udp_impair; do
  ! grep -qxF "$f" "$tmp/paths" || fail "the package holds $f"
done
! grep -q '^\./usr/local' "$tmp/paths" || fail "the package holds files under /usr/local"
grep -q ' ./etc/telemand/urdf -> /usr/share/telemand/urdf$' "$tmp/contents" || fail "/etc/telemand/urdf is not a link to /usr/share/telemand/urdf"
grep -q ' ./etc/telemand/scenarios -> /usr/share/telemand/scenarios$' "$tmp/contents" || fail "/etc/telemand/scenarios is not a link"
awk '$2 != "root/root" {print; bad=1} END {exit bad}' "$tmp/contents" || fail "files not owned by root/root (above)"
pass "contents: binaries, 4 plugins, SDK, /etc/telemand (+ urdf, scenarios links), data, unit, man pages, docs"

mkdir "$tmp/root"
dpkg-deb -x "$deb" "$tmp/root"
for f in usr/bin/telemand usr/bin/telemandctl usr/bin/telemand-robot usr/bin/telemand-ft-emulator \
  usr/bin/telemand-backend-check usr/lib/telemand/plugins/libtelemand_sim_ode.so; do
  file -b "$tmp/root/$f" | grep -q ', stripped' || fail "$f is not stripped: $(file -b "$tmp/root/$f")"
done
# Every shared library an ELF file of the package needs comes from a package in Depends.
while read -r soname; do
  lib=$(ldconfig -p | awk -v s="$soname" '$1 == s {print $NF; exit}')
  [ -n "$lib" ] || fail "$soname (NEEDED) is not known to ldconfig"
  owner=$(dpkg -S "$(readlink -f "$lib")" 2>/dev/null | head -1 | cut -d: -f1) || true
  [ -n "$owner" ] || owner=$(dpkg -S "$lib" 2>/dev/null | head -1 | cut -d: -f1) || true
  [ -n "$owner" ] || fail "no package owns $lib ($soname)"
  grep -qxF "$owner" "$tmp/depends" || fail "$soname is in $owner, which Depends does not name"
done < <(find "$tmp/root/usr/bin" "$tmp/root/usr/lib/telemand/plugins" -type f -exec readelf -d {} + 2>/dev/null |
  sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p' | sort -u)
pass "ELF files stripped; every NEEDED library's package is in Depends"

# 3. Man pages against the programs' --help: every option of each program's usage text is in
#    its page, every telemandctl command has an entry; man reports no warning.
man_text() { gzip -dc "$tmp/root/usr/share/man/$1" | sed 's/\\-/-/g; s/\\f[BIRP]//g'; }
for pair in telemand:man8/telemand.8.gz:daemon/telemand telemandctl:man1/telemandctl.1.gz:tools/telemandctl/telemandctl \
  telemand-robot:man1/telemand-robot.1.gz:tools/robot/telemand-robot \
  telemand-ft-emulator:man1/telemand-ft-emulator.1.gz:tools/ft_emulator/telemand-ft-emulator \
  telemand-backend-check:man1/telemand-backend-check.1.gz:tools/backend_check/telemand-backend-check; do
  IFS=: read -r prog page exe <<< "$pair"
  grep -qxF "./usr/share/man/$page" "$tmp/paths" || fail "the package lacks the man page $page"
  gzip -t "$tmp/root/usr/share/man/$page" || fail "$page is not gzip"
  man_text "$page" > "$tmp/$prog.man"
  # telemand-backend-check prints its usage on stderr with exit 2; the others on stdout, exit 0.
  "$bin/$exe" --help > "$tmp/$prog.help" 2>&1 || [ "$prog" = telemand-backend-check ] || fail "$prog --help exited $?"
  grep -q "usage: $prog" "$tmp/$prog.help" || fail "$prog --help prints no usage: $(cat "$tmp/$prog.help")"
  n=0
  for o in $(grep -o -- '--[a-z][a-z-]*' "$tmp/$prog.help" | sort -u); do
    grep -qF -- "$o" "$tmp/$prog.man" || fail "$prog($page) does not describe $o ($prog --help)"
    n=$((n + 1))
  done
  if command -v man >/dev/null; then
    warn=$(LC_ALL=C.UTF-8 MANWIDTH=80 man --warnings -E UTF-8 -l "$tmp/root/usr/share/man/$page" 2>&1 >/dev/null)
    [ -z "$warn" ] || fail "man --warnings on $page: $warn"
  fi
  echo "man page $page: all $n options of $prog --help"
done
for c in $(sed -n '/^commands:/,/^$/s/^  \([a-z]\+\) .*/\1/p' "$tmp/telemandctl.help"); do
  grep -q "^\.B[RI]\? \"\?$c\b" "$tmp/telemandctl.man" || fail "telemandctl(1) has no entry for the command $c"
done
pass "man pages: every option of the five programs' --help, every command of telemandctl"

# 4. lintian.
lintian_rc=0
lintian --info --display-info --fail-on error,warning "$deb" > "$tmp/lintian.log" 2>&1 || lintian_rc=$?
echo "--- lintian $(lintian --version | awk '{print $2}')"
cat "$tmp/lintian.log"
echo "---"
[ "$lintian_rc" = 0 ] || fail "lintian reports errors or warnings (above; docs/packaging.md \"lintian\")"
pass "lintian: no error, no warning"

# 5. Install.
if command -v apt-get >/dev/null; then
  DEBIAN_FRONTEND=noninteractive apt-get "${lock[@]}" install -y --no-install-recommends "$deb" > "$tmp/apt.log" 2>&1 ||
    { cat "$tmp/apt.log"; fail "apt-get install $deb"; }
  cat "$tmp/apt.log"
  # The packages apt pulled in for Depends (its "NEW packages" list), removed again by the trap.
  new_packages=$(sed -n '/^The following NEW packages will be installed:/,/^[^ ]/{/^  /p}' "$tmp/apt.log" |
    tr ' ' '\n' | grep -v -e '^$' -e '^telemand$' | tr '\n' ' ' || true)
  [ -z "$new_packages" ] || echo "apt pulled in: $new_packages"
else
  dpkg -i "$deb" > "$tmp/dpkg.log" 2>&1 || { cat "$tmp/dpkg.log"; fail "dpkg -i $deb"; }
  cat "$tmp/dpkg.log"
fi
installed || fail "telemand is not 'install ok installed' after the install"
gid=$(getent group telemand | cut -d: -f3) || fail "no group telemand after the install"
# A system group: adduser's range FIRST_SYSTEM_GID..LAST_SYSTEM_GID (100..999 by default).
[ "$gid" -ge 100 ] && [ "$gid" -le 999 ] || fail "group telemand has gid $gid, not a system gid (100..999)"
pass "installed; group telemand (gid $gid)"
dpkg-query -W -f='${Conffiles}\n' telemand | grep -q '^ /etc/telemand/telemand.yaml [0-9a-f]\{32\}$' ||
  fail "dpkg does not record /etc/telemand/telemand.yaml as a conffile"
cmp "$src/config/telemand.yaml" /etc/telemand/telemand.yaml || fail "/etc/telemand/telemand.yaml is not config/telemand.yaml"

check_rc=0
check=$(env -u TELEMAND_PLUGIN_PATH LD_DEBUG=files telemand --check-config /etc/telemand/telemand.yaml 2>&1) || check_rc=$?
[ "$check_rc" = 0 ] || { echo "$check"; fail "telemand --check-config /etc/telemand/telemand.yaml exited $check_rc"; }
grep -q 'telemand: ok: /etc/telemand/telemand.yaml is valid' <<< "$check" || { echo "$check"; fail "no 'ok' line"; }
grep -q 'file=/usr/lib/telemand/plugins/libtelemand_sim_ode.so' <<< "$check" || { echo "$check"; fail "sim_ode not loaded from /usr/lib/telemand/plugins"; }
echo "$(command -v telemand) --check-config /etc/telemand/telemand.yaml: $(grep 'telemand: ok' <<< "$check")"
pass "check-config of the installed configuration: exit 0, plugin from /usr/lib/telemand/plugins"

run=$(env -u TELEMAND_PLUGIN_PATH telemand --config /etc/telemand/telemand.yaml --instance "deb_test_$$" \
  --clock lockstep --duration 0.5 2>&1) || { echo "$run"; fail "lockstep run of the installed configuration"; }
# 0.5 s of run, then the 300 ms safe hold of the shutdown (docs/service.md "Stopping").
grep -q 'telemand: stopped after 0.800 s (exit code 0)' <<< "$run" || { echo "$run"; fail "lockstep run did not end as expected"; }
pass "installed telemand ran /etc/telemand/telemand.yaml in lockstep for 0.5 s: exit 0"

[ "$(pkg-config --variable=plugindir telemand-backend)" = /usr/lib/telemand/plugins ] ||
  fail "pkg-config telemand-backend plugindir: $(pkg-config --variable=plugindir telemand-backend)"
pass "SDK: pkg-config telemand-backend plugindir /usr/lib/telemand/plugins"

unit=/usr/lib/systemd/system/telemand.service
for line in "ExecStart=/usr/bin/telemand --config \${TELEMAND_CONFIG} \$TELEMAND_ARGS" \
  "Environment=TELEMAND_CONFIG=/etc/telemand/telemand.yaml" "Group=telemand" "LimitRTPRIO=99" \
  "LimitMEMLOCK=infinity" "Type=notify" "Documentation=file:///usr/share/doc/telemand/service.md man:systemd.service(5)"; do
  grep -qxF "$line" "$unit" || fail "$unit lacks the line: $line"
done
if command -v systemd-analyze >/dev/null; then
  verify=$(systemd-analyze verify "$unit" 2>&1) || { echo "$verify"; fail "systemd-analyze verify $unit"; }
  ! grep -qi -e unknown -e ignoring <<< "$verify" || { echo "$verify"; fail "systemd-analyze verify $unit complains"; }
fi
if [ -d /run/systemd/system ]; then
  systemctl start telemand.service || { journalctl -u telemand -n 50 --no-pager; fail "systemctl start telemand"; }
  systemctl is-active --quiet telemand.service || fail "telemand.service is not active after start"
  [ "$(stat -c %G /dev/shm/telemand.default)" = telemand ] || fail "the daemon's shared memory is not in group telemand"
  systemctl stop telemand.service || fail "systemctl stop telemand"
  ! systemctl is-active --quiet telemand.service || fail "telemand.service still active after stop"
  pass "unit started (active, shared memory in group telemand) and stopped"
else
  echo "SKIPPED (part): starting and stopping telemand.service: systemd is not PID 1 here (no /run/systemd/system; PID 1 is $(ps -p 1 -o comm=))"
fi

# 6. Purge.
dpkg --purge telemand > "$tmp/purge.log" 2>&1 || { cat "$tmp/purge.log"; fail "dpkg --purge telemand"; }
cat "$tmp/purge.log"
! present || fail "telemand still known to dpkg after purge: $(dpkg-query -W -f='${Status}' telemand)"
for f in /etc/telemand /usr/bin/telemand /usr/bin/telemandctl /usr/bin/telemand-robot /usr/lib/telemand \
  /usr/lib/systemd/system/telemand.service /usr/share/telemand /usr/include/telemand /usr/share/doc/telemand; do
  [ ! -e "$f" ] && [ ! -L "$f" ] || fail "$f is left after the purge"
done
getent group telemand >/dev/null || fail "the purge removed the group telemand (docs/packaging.md: it is kept)"
pass "purged: /etc/telemand, binaries, plugins, unit, data and docs gone; group telemand kept (removed by this test's cleanup if it created it)"
