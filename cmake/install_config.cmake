# Run by `cmake --install` and cpack (install(SCRIPT), component obms): the
# installed obms.toml and obms.service, made with the prefix of this install
# (cpack installs with /usr whatever the build tree was configured with).
# Inputs: OBMS_SOURCE_DIR, OBMS_BINARY_DIR, CMAKE_INSTALL_PREFIX.
#
# The installed config differs from etc/obms.toml (which runs from the
# checkout) in two values only: the worlds where this install puts them and
# a database in /var/lib/obms, the unit's StateDirectory.
set(prefix "${CMAKE_INSTALL_PREFIX}")
if(prefix STREQUAL "/usr")
  set(sysconf "/etc")   # the package: /etc/obms/obms.toml
else()
  set(sysconf "${prefix}/etc")
endif()
set(stage "${OBMS_BINARY_DIR}/package-stage")
file(MAKE_DIRECTORY "${stage}")

file(READ "${OBMS_SOURCE_DIR}/etc/obms.toml" toml)
foreach(edit "world = \"worlds/corridor.json\"|world = \"${prefix}/share/obms/worlds/corridor.json\""
             "db = \"\"|db = \"/var/lib/obms/obms.sqlite\"")
  string(REPLACE "|" ";" edit "${edit}")
  list(GET edit 0 from)
  list(GET edit 1 to)
  string(FIND "${toml}" "\n${from}\n" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "cmake/install_config.cmake: etc/obms.toml no longer has the line '${from}'")
  endif()
  string(REPLACE "\n${from}\n" "\n${to}\n" toml "${toml}")
endforeach()
file(WRITE "${stage}/obms.toml" "${toml}")

# The unit names the package's paths (/usr/bin/obms, /etc/obms/obms.toml);
# another prefix gets its own.
file(READ "${OBMS_SOURCE_DIR}/etc/systemd/obms.service" unit)
string(REPLACE "/usr/bin/obms" "${prefix}/bin/obms" unit "${unit}")
string(REPLACE "/usr/share/doc/obms" "${prefix}/share/doc/obms" unit "${unit}")
string(REPLACE "/etc/obms/obms.toml" "${sysconf}/obms/obms.toml" unit "${unit}")
file(WRITE "${stage}/obms.service" "${unit}")

file(INSTALL DESTINATION "${sysconf}/obms" TYPE FILE PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ
     FILES "${stage}/obms.toml")
file(INSTALL DESTINATION "${prefix}/lib/systemd/system" TYPE FILE PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ
     FILES "${stage}/obms.service")
