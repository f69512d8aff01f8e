file(GLOB CONTROLLER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(phevsim_controller STATIC ${CONTROLLER_SOURCES})
target_include_directories(phevsim_controller PUBLIC ${PROJECT_SOURCE_DIR})
# libtorch headers are heavy: only the forecaster's .cpp includes them.
target_link_libraries(phevsim_controller PUBLIC phevsim_plant PkgConfig::FUZZYLITE ${TORCH_LIBRARIES})
target_compile_definitions(phevsim_controller PRIVATE PHEVSIM_SOURCE_DIR="${PHEVSIM_SOURCE_DIR}")
add_subdirectory(tuning)
