# registration/: FPFH features, SAC-IA, ICP, and poses of templates in scenes.
target_sources(svkit PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/fpfh.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/localize.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/registration.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/registration_icp.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/registration_sac_ia.cpp
)
