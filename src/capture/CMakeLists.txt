# capture/: Velodyne captures: pcap/pcapng reading and writing, packet decoding, calibrations.
target_sources(svkit PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/pcap.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/velodyne.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/velodyne_calib.cpp
)
