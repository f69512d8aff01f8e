# DDS adapters around plant, controller and logger (DESIGN §1, §6): participant and
# QoS set-up in one place (dds_setup), thin services, validation on receipt.
file(GLOB SERVICES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(phevsim_services STATIC ${SERVICES_SOURCES})
target_include_directories(phevsim_services PUBLIC ${PROJECT_SOURCE_DIR})
# The services reuse the orchestrator's loading, simulation set-up and writers (one
# place formats the trace and the summary); the orchestrator links back to start them:
# a cycle of static libraries, which CMake resolves.
target_link_libraries(phevsim_services PUBLIC phevsim_orchestrator phevsim_dds_types fastrtps fastcdr
                                              spdlog::spdlog Threads::Threads)
