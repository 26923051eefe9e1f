# maf_crazyflie: CRTP, the UDP and Crazyradio links, the client, CFDrone2D (a swarm drone) and the virtual
# Crazyflie.
maf_library(crazyflie
  SOURCES cf_drone.cpp client.cpp crtp.cpp link.cpp pilot.cpp radio.cpp virtual_crazyflie.cpp virtual_crazyflies.cpp
          virtual_radio.cpp
  PUBLIC maf::sdk maf::swarm
  PRIVATE PkgConfig::libusb)
