# registration/: FPFH features, SAC-IA, ICP, and poses of templates in scenes.
target_sources(svkit PRIVATE
  fpfh.cpp localize.cpp registration.cpp registration_icp.cpp registration_sac_ia.cpp)
