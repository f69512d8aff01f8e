find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
include(GoogleTest)

# One executable per test file, linked to the library of the folder it mirrors:
# tests/plant/battery_test.cpp -> plant_battery_test, linked to phevsim_plant.
set(LIB_plant phevsim_plant)
set(LIB_controller phevsim_controller)
set(LIB_orchestrator phevsim_orchestrator)
set(LIB_services phevsim_services)
foreach(area plant controller orchestrator services)
  file(GLOB AREA_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/*_test.cpp)
  foreach(test_source ${AREA_TESTS})
    get_filename_component(test_name ${test_source} NAME_WE)
    set(target ${area}_${test_name})
    add_executable(${target} ${test_source})
    target_link_libraries(${target} PRIVATE ${LIB_${area}} GTest::gtest_main GTest::gmock)
    target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(${target} PRIVATE PHEVSIM_SOURCE_DIR="${PHEVSIM_SOURCE_DIR}"
                                                 PHEVSIM_BINARY="$<TARGET_FILE:phevsim>")
    add_dependencies(${target} phevsim)
    gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
  endforeach()
endforeach()

# Benchmarks (run with `deploy/dev.sh bench`; speed is never asserted by a test).
file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
if(BENCH_SOURCES)
  add_executable(phevsim_bench ${BENCH_SOURCES})
  target_link_libraries(phevsim_bench PRIVATE phevsim_orchestrator benchmark::benchmark)
  target_compile_definitions(phevsim_bench PRIVATE PHEVSIM_SOURCE_DIR="${PHEVSIM_SOURCE_DIR}"
                                                 PHEVSIM_BINARY="$<TARGET_FILE:phevsim>")
  target_include_directories(phevsim_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_dependencies(phevsim_bench phevsim)
endif()
