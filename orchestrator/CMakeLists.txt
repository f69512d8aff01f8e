file(GLOB ORCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER ORCH_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
add_library(phevsim_orchestrator STATIC ${ORCH_SOURCES})
target_include_directories(phevsim_orchestrator PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(phevsim_orchestrator PUBLIC phevsim_controller spdlog::spdlog)
# The DDS path of `phevsim run` (orchestrator/dds_*.cpp) uses the services.
target_link_libraries(phevsim_orchestrator PUBLIC phevsim_services)
target_compile_definitions(phevsim_orchestrator PRIVATE PHEVSIM_SOURCE_DIR="${PHEVSIM_SOURCE_DIR}")

add_executable(phevsim main.cpp)
target_link_libraries(phevsim PRIVATE phevsim_orchestrator)
