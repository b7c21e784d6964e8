# capture/: Velodyne captures: pcap/pcapng reading and writing, packet decoding, calibrations.
target_sources(svkit PRIVATE
  pcap.cpp velodyne.cpp velodyne_calib.cpp)
