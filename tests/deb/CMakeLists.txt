# The Debian package end to end (tests/deb/test_deb.sh, docs/packaging.md): cpack of this tree,
# contents, man pages against --help, lintian, apt-get install, telemand --check-config
# /etc/telemand/telemand.yaml, the unit where systemd is PID 1, purge. Root only: it installs a
# package on the machine (exit 77 = skipped when not root or without dpkg); the trap leaves the
# machine as it found it. One cmake --install of the tree at a time (RESOURCE_LOCK, tests/tools).
add_test(NAME deb_package
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_deb.sh ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR} ${CMAKE_CPACK_COMMAND})
set_tests_properties(deb_package PROPERTIES LABELS "deb" TIMEOUT 900 SKIP_RETURN_CODE 77
  RESOURCE_LOCK telemand_build_install)
