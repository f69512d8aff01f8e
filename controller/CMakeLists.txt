file(GLOB CONTROLLER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(phevsim_controller STATIC ${CONTROLLER_SOURCES})
target_include_directories(phevsim_controller PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(phevsim_controller PUBLIC phevsim_plant)
