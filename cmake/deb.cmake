# The Debian package (`make deb`, docs/packaging.md): CPack's DEB generator on this build tree.
#   cpack --config build/CPackConfig.cmake     ->  build/deb/telemand_<version>-<release>_<arch>.deb
# The package holds three install components of this tree, installed with prefix /usr into
# CPack's staging directory (DESTDIR):
#   telemand  binaries, backend plugins (/usr/lib/telemand/plugins: the daemon's own search entry
#             <exe>/../lib/telemand/plugins), URDFs and scenarios (/usr/share/telemand), docs,
#             the systemd unit rendered for /usr
#   sdk       backend_abi.h, the CMake package and telemand-backend.pc (cmake/sdk.cmake)
#   deb       what only the package has (EXCLUDE_FROM_ALL: `make install` never installs it):
#             /etc/telemand/telemand.yaml (conffile) with the symlinks urdf/ and scenarios/ to
#             /usr/share/telemand so that its relative paths resolve, the unit rendered again for
#             the package (TELEMAND_CONFIG=/etc/telemand/telemand.yaml, Group=telemand), the man
#             pages, copyright and changelog (gzip -9n: no time stamp in the header), the lintian
#             overrides (packaging/deb/lintian-overrides, each one explained there).
# Maintainer scripts and the conffiles list: packaging/deb/. Depends come from dpkg-shlibdeps.

set(TELEMAND_DEB_DIR "${CMAKE_SOURCE_DIR}/packaging/deb")

install(FILES config/telemand.yaml DESTINATION /etc/telemand COMPONENT deb EXCLUDE_FROM_ALL)
install(CODE "
  set(_root \"\$ENV{DESTDIR}\")
  # The configuration's relative urdf:/scenario: paths resolve against /etc/telemand.
  foreach(_d urdf scenarios)
    file(CREATE_LINK \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/telemand/\${_d}\"
         \"\${_root}/etc/telemand/\${_d}\" SYMBOLIC)
  endforeach()
  # The SDK's pkg-config file is architecture independent (a header-only SDK; the plugin
  # directory /usr/lib/telemand/plugins has no multiarch part): /usr/share/pkgconfig, which the
  # cross-compilation wrappers of pkg-config search too (lintian
  # pkg-config-unavailable-for-cross-compilation for /usr/lib/pkgconfig).
  file(MAKE_DIRECTORY \"\${_root}\${CMAKE_INSTALL_PREFIX}/share/pkgconfig\")
  file(RENAME \"\${_root}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}/pkgconfig/telemand-backend.pc\"
       \"\${_root}\${CMAKE_INSTALL_PREFIX}/share/pkgconfig/telemand-backend.pc\")
  file(REMOVE_RECURSE \"\${_root}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}/pkgconfig\")
  # One configuration: the conffile. The telemand component's copy under /usr/share is dropped.
  file(REMOVE \"\${_root}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/telemand/telemand.yaml\")

  # The unit of the package: the template of the telemand component, with the conffile as the
  # configuration and the daemon's effective group telemand (its shared memory belongs to it).
  set(TELEMAND_UNIT_BINDIR \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}\")
  set(TELEMAND_UNIT_DATADIR /etc/telemand)
  set(TELEMAND_UNIT_DOCDIR \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DOCDIR}\")
  configure_file(\"${CMAKE_SOURCE_DIR}/config/telemand.service.in\" \"${CMAKE_BINARY_DIR}/deb-stage/telemand.service\" @ONLY)
  file(READ \"${CMAKE_BINARY_DIR}/deb-stage/telemand.service\" _unit)
  string(REPLACE \"\\n#Group=telemand\\n\" \"\\nGroup=telemand\\n\" _grouped \"\${_unit}\")
  if(_grouped STREQUAL _unit)
    message(FATAL_ERROR \"cmake/deb.cmake: config/telemand.service.in has no line '#Group=telemand' to enable\")
  endif()
  file(WRITE \"${CMAKE_BINARY_DIR}/deb-stage/telemand.service\" \"\${_grouped}\")
  file(INSTALL DESTINATION \"\${CMAKE_INSTALL_PREFIX}/lib/systemd/system\" TYPE FILE
       FILES \"${CMAKE_BINARY_DIR}/deb-stage/telemand.service\")

  # Man pages, changelog and copyright (Debian policy 12.1, 12.5, 12.7).
  foreach(_pair \"telemand.8;man/man8\" \"telemandctl.1;man/man1\" \"telemand-robot.1;man/man1\"
                \"telemand-ft-emulator.1;man/man1\" \"telemand-backend-check.1;man/man1\" \"changelog;doc/telemand\")
    list(GET _pair 0 _f)
    list(GET _pair 1 _to)
    set(_out \"\${_f}\")
    if(_f STREQUAL changelog)
      set(_out changelog.Debian)
    endif()
    file(MAKE_DIRECTORY \"\${_root}\${CMAKE_INSTALL_PREFIX}/share/\${_to}\")
    execute_process(COMMAND gzip -9nc \"${TELEMAND_DEB_DIR}/\${_f}\"
                    OUTPUT_FILE \"\${_root}\${CMAKE_INSTALL_PREFIX}/share/\${_to}/\${_out}.gz\" RESULT_VARIABLE _rc)
    if(NOT _rc EQUAL 0)
      message(FATAL_ERROR \"cmake/deb.cmake: gzip of packaging/deb/\${_f} failed (\${_rc})\")
    endif()
  endforeach()
  file(INSTALL DESTINATION \"\${CMAKE_INSTALL_PREFIX}/share/doc/telemand\" TYPE FILE
       PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ FILES \"${TELEMAND_DEB_DIR}/copyright\")
  file(INSTALL DESTINATION \"\${CMAKE_INSTALL_PREFIX}/share/lintian/overrides\" TYPE FILE
       RENAME telemand FILES \"${TELEMAND_DEB_DIR}/lintian-overrides\")
" COMPONENT deb EXCLUDE_FROM_ALL)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME telemand)
set(CPACK_PACKAGE_VERSION "${PROJECT_VERSION}")
set(CPACK_DEBIAN_PACKAGE_RELEASE 1)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_PACKAGE_DIRECTORY "${CMAKE_BINARY_DIR}/deb")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_INSTALL_CMAKE_PROJECTS
    "${CMAKE_BINARY_DIR};telemand;telemand;/"
    "${CMAKE_BINARY_DIR};telemand;sdk;/"
    "${CMAKE_BINARY_DIR};telemand;deb;/")
set(CPACK_STRIP_FILES ON)
set(TELEMAND_DEB_MAINTAINER "telemand developers <dev@telemand.local>" CACHE STRING
    "Maintainer field of the Debian package (docs/packaging.md)")
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "${TELEMAND_DEB_MAINTAINER}")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_COMPRESSION_TYPE xz)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# adduser: postinst creates the group (init-system-helpers, prerm's deb-systemd-invoke, is
# essential in Debian 12: no Depends, lintian depends-on-essential-package-without-using-version).
set(CPACK_DEBIAN_PACKAGE_DEPENDS "adduser")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "gnuplot-nox")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "real-time bimanual force-feedback telemanipulation daemon")
# CPack puts the summary first and indents the rest (Debian policy 5.6.13).
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
    "telemand runs the operator and avatar arms of a bimanual telemanipulation
setup at 1 kHz (SCHED_FIFO threads), with hardware backends loaded as
plugins and an ODE simulation as the default backend. The package holds
the daemon, the inspector telemandctl, the robot process, the F/T sensor
emulator, the backend checker, the backend plugins, the backend SDK
(header, CMake package, pkg-config file), the configuration in
/etc/telemand and the systemd unit telemand.service.")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA "${TELEMAND_DEB_DIR}/conffiles;${TELEMAND_DEB_DIR}/postinst;${TELEMAND_DEB_DIR}/prerm;${TELEMAND_DEB_DIR}/postrm")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
