# services: the DDS adapters around plant, controller and logger, the monitor and the
# farm worker (docs/architecture.md §1, §6); participant and QoS set-up in one place (dds_setup),
# validation on receipt. They host the simulation core and know nothing of the
# orchestration above them.
file(GLOB SERVICES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(phevsim_services STATIC ${SERVICES_SOURCES})
add_library(phevsim::services ALIAS phevsim_services)
target_include_directories(phevsim_services PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(phevsim_services PUBLIC phevsim_sim phevsim_dds_types fastrtps fastcdr spdlog::spdlog
                                              Threads::Threads OpenSSL::Crypto)
