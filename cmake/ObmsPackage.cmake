# Install rules and the Debian packages (docs/deploy.md).
#   cmake --install build --prefix /usr/local      # or
#   (cd build && cpack)                             # build/obms_*.deb, build/rcss_*.deb
# Two components, one package each: obms (the robot's PC: the daemon, the
# unit, the config, the tools that work on its data) and rcss (the
# operator's laptop: the client alone, no user, no service).
#
# `cpack` and `cmake --install` do not build: they take the binaries the
# build tree already has (CMAKE_SKIP_INSTALL_ALL_DEPENDENCY), so packaging
# after scripts/test costs no second build and no rebuild of targets the
# packages do not hold. Build them first:
#   cmake --build build --target obms_packaged

# Literal lib/ for systemd's and sysusers' directories: GNUInstallDirs' LIBDIR
# is lib/x86_64-linux-gnu on Debian, where neither looks.
include(GNUInstallDirs)
set(CMAKE_SKIP_INSTALL_ALL_DEPENDENCY ON)

set(obms_robot_programs obms obms-store board-emu experiment worldgen)
add_custom_target(obms_packaged DEPENDS ${obms_robot_programs} rcss)

install(TARGETS ${obms_robot_programs} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT obms)
install(TARGETS rcss RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT rcss)

# obms.toml (in /etc/obms for the package) and obms.service, made for the
# prefix of the install itself (cmake/install_config.cmake).
install(CODE "set(OBMS_SOURCE_DIR \"${PROJECT_SOURCE_DIR}\")\nset(OBMS_BINARY_DIR \"${PROJECT_BINARY_DIR}\")"
        COMPONENT obms)
install(SCRIPT cmake/install_config.cmake COMPONENT obms)
install(FILES etc/sysusers.d/obms.conf DESTINATION lib/sysusers.d COMPONENT obms)
# A template, not an active rule: it needs the boards' serial numbers.
install(FILES etc/udev/70-obms.rules DESTINATION ${CMAKE_INSTALL_DATADIR}/obms/udev COMPONENT obms)
install(DIRECTORY etc/worlds/ DESTINATION ${CMAKE_INSTALL_DATADIR}/obms/worlds COMPONENT obms)
install(FILES etc/obms.toml DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples RENAME obms.checkout.toml COMPONENT obms)
install(FILES docs/deploy.md README.md proto/PROTOCOL.md proto/FOXGLOVE.md proto/MQTT.md store/SCHEMA.md
        DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/obms COMPONENT obms)
install(FILES hal/boards/README.md DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/obms RENAME BOARDS.md COMPONENT obms)
install(FILES rcss/README.md proto/PROTOCOL.md DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/rcss COMPONENT rcss)
install(FILES rcss/rcss.example.toml etc/udev/70-obms.rules DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/rcss/examples COMPONENT rcss)

# ---- CPack: Debian packages -------------------------------------------------
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME obms)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "obms maintainers <obms@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL obms rcss)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
# Another package release of the same version (an upgrade; the package
# test's): cpack -D CPACK_DEBIAN_PACKAGE_RELEASE=2.
set(CPACK_DEBIAN_PACKAGE_RELEASE 1)
# Runtime libraries from the binaries themselves (dpkg-shlibdeps): Debian
# 12's libssl3, libsqlite3-0, libsystemd0, libmosquitto1, libstdc++6...
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_STRIP_FILES ON)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_OBMS_PACKAGE_NAME obms)
set(CPACK_DEBIAN_RCSS_PACKAGE_NAME rcss)
set(CPACK_DEBIAN_OBMS_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_RCSS_PACKAGE_SECTION misc)
# useradd/groupadd (passwd) for the user where systemd-sysusers is missing.
set(CPACK_DEBIAN_OBMS_PACKAGE_DEPENDS "passwd")
set(CPACK_DEBIAN_OBMS_PACKAGE_RECOMMENDS "systemd")
set(CPACK_DEBIAN_OBMS_PACKAGE_SUGGESTS "rcss")
string(CONCAT CPACK_DEBIAN_OBMS_DESCRIPTION
       "obms onboard daemon and tools for a teach-by-driving robot\n"
       "The daemon as a systemd service (enabled, not started: edit /etc/obms/obms.toml first), "
       "its system user, the simulator worlds, obms-store, board-emu, experiment and worldgen.")
string(CONCAT CPACK_DEBIAN_RCSS_DESCRIPTION
       "rcss: remote control and supervision client of an obms robot\n"
       "For the operator's laptop: status, teleoperation by joystick or keyboard, teaching, "
       "recording and retraining requests over the obms protocol.")
set(obms_debian ${PROJECT_SOURCE_DIR}/etc/debian/obms)
set(CPACK_DEBIAN_OBMS_PACKAGE_CONTROL_EXTRA
    ${obms_debian}/conffiles ${obms_debian}/postinst ${obms_debian}/prerm ${obms_debian}/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
