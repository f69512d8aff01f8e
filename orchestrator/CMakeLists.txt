# orchestrator/core: the simulation core — configuration loading, the in-process runner,
# observers, summary, trace, farm specification. No DDS.
file(GLOB SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp)
add_library(phevsim_sim STATIC ${SIM_SOURCES})
add_library(phevsim::sim ALIAS phevsim_sim)
target_include_directories(phevsim_sim PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:include/phevsim>)
target_link_libraries(phevsim_sim PUBLIC phevsim_controller CLI11::CLI11)

# orchestrator/python: the Python module on top of sim (docs/user-guide.md, "Python").
add_subdirectory(python)

if(NOT PHEVSIM_WITH_DDS)
  return()
endif()

# orchestrator/dds: the DDS orchestration — the lock-step clock of `phevsim run`, the farm
# scheduler, the child processes they start. Above the services.
file(GLOB ORCHESTRATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dds/*.cpp)
add_library(phevsim_orchestration STATIC ${ORCHESTRATION_SOURCES})
add_library(phevsim::orchestration ALIAS phevsim_orchestration)
target_link_libraries(phevsim_orchestration PUBLIC phevsim_services)

# orchestrator/studies: studies built of many runs — ranking against DP, the forecaster's
# dataset, the reproduction of the paper.
file(GLOB STUDIES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/studies/*.cpp)
add_library(phevsim_studies STATIC ${STUDIES_SOURCES})
add_library(phevsim::studies ALIAS phevsim_studies)
target_link_libraries(phevsim_studies PUBLIC phevsim_orchestration phevsim_forecaster_training)

# orchestrator/dashboard: `phevsim dashboard`, the live view and the results in a browser:
# Boost.Beast (header only) and the page of web/ with uPlot, installed by `npm ci` from
# web/package-lock.json at build time and compiled into the program.
find_package(Boost 1.74 REQUIRED)
find_program(NPM npm)
set(DASHBOARD_WEB ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/web)
set(DASHBOARD_NPM ${CMAKE_CURRENT_BINARY_DIR}/dashboard_web)
set(PHEVSIM_DASHBOARD_NODE_MODULES ${DASHBOARD_NPM}/node_modules CACHE INTERNAL "the dashboard's npm packages")
add_custom_command(
  OUTPUT ${DASHBOARD_NPM}/npm-ci.stamp ${DASHBOARD_NPM}/node_modules/uplot/dist/uPlot.iife.min.js
         ${DASHBOARD_NPM}/node_modules/uplot/dist/uPlot.min.css
  COMMAND ${CMAKE_COMMAND} -DNPM=${NPM} -DWEB_DIR=${DASHBOARD_WEB} -DWORK_DIR=${DASHBOARD_NPM} -P
          ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/npm_ci.cmake
  DEPENDS ${DASHBOARD_WEB}/package.json ${DASHBOARD_WEB}/package-lock.json
          ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/npm_ci.cmake
  COMMENT "npm ci: the dashboard's uPlot and playwright-core (orchestrator/dashboard/web/package-lock.json)"
  VERBATIM)
set(DASHBOARD_PAGE_FILES
    "/index.html=text/html=${DASHBOARD_WEB}/index.html"
    "/dashboard.js=text/javascript=${DASHBOARD_WEB}/dashboard.js"
    "/dashboard.css=text/css=${DASHBOARD_WEB}/dashboard.css"
    "/uPlot.iife.min.js=text/javascript=${DASHBOARD_NPM}/node_modules/uplot/dist/uPlot.iife.min.js"
    "/uPlot.min.css=text/css=${DASHBOARD_NPM}/node_modules/uplot/dist/uPlot.min.css")
list(JOIN DASHBOARD_PAGE_FILES "|" DASHBOARD_PAGE_LIST)
set(DASHBOARD_EMBEDDED ${CMAKE_CURRENT_BINARY_DIR}/dashboard_embedded_files.cpp)
add_custom_command(
  OUTPUT ${DASHBOARD_EMBEDDED}
  COMMAND ${CMAKE_COMMAND} "-DFILES=${DASHBOARD_PAGE_LIST}" -DOUTPUT=${DASHBOARD_EMBEDDED} -P
          ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/embed_files.cmake
  DEPENDS ${DASHBOARD_WEB}/index.html ${DASHBOARD_WEB}/dashboard.js ${DASHBOARD_WEB}/dashboard.css
          ${DASHBOARD_NPM}/npm-ci.stamp ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/embed_files.cmake
  COMMENT "the dashboard's page compiled into the program"
  VERBATIM)
file(GLOB DASHBOARD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/*.cpp)
add_library(phevsim_dashboard STATIC ${DASHBOARD_SOURCES} ${DASHBOARD_EMBEDDED})
add_library(phevsim::dashboard ALIAS phevsim_dashboard)
target_link_libraries(phevsim_dashboard PUBLIC phevsim_studies Boost::headers)

# orchestrator/cli: the commands and the `phevsim` program.
file(GLOB CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
list(FILTER CLI_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
add_library(phevsim_cli STATIC ${CLI_SOURCES})
add_library(phevsim::cli ALIAS phevsim_cli)
target_link_libraries(phevsim_cli PUBLIC phevsim_dashboard)

add_executable(phevsim cli/main.cpp)
target_link_libraries(phevsim PRIVATE phevsim_cli)
