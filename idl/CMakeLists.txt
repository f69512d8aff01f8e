# Protobuf schemas of configuration and results (DDS topic types arrive with the services).
set(PHEVSIM_PROTOS options.proto vehicle.proto controllers.proto scenario.proto results.proto)
add_library(phevsim_idl STATIC ${PHEVSIM_PROTOS})
target_link_libraries(phevsim_idl PUBLIC protobuf::libprotobuf)
target_include_directories(phevsim_idl PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET phevsim_idl LANGUAGE cpp IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR})
set_target_properties(phevsim_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)
