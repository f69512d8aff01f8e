# `npm ci` of the dashboard's page (WEB_DIR/package.json and package-lock.json, the
# pinned uPlot and playwright-core) into WORK_DIR, at build time; fails the build with
# what to do when npm is missing or the packages cannot be installed.
file(MAKE_DIRECTORY "${WORK_DIR}")
file(COPY "${WEB_DIR}/package.json" "${WEB_DIR}/package-lock.json" DESTINATION "${WORK_DIR}")
if(NOT NPM)
  message(FATAL_ERROR "dashboard: npm not found: install nodejs and npm (deploy/install-deps.sh); the page's uPlot is installed from orchestrator/dashboard/web/package-lock.json with `npm ci`")
endif()
execute_process(COMMAND "${NPM}" ci --no-audit --no-fund --loglevel=error WORKING_DIRECTORY "${WORK_DIR}"
                RESULT_VARIABLE status OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT status EQUAL 0 OR NOT EXISTS "${WORK_DIR}/node_modules/uplot/dist/uPlot.iife.min.js")
  message(FATAL_ERROR "dashboard: `npm ci` in ${WORK_DIR} failed (status ${status}): node_modules/uplot is missing.\n"
                      "The page bundles uPlot pinned by orchestrator/dashboard/web/package-lock.json: npm must reach its registry.\n${out}${err}")
endif()
file(TOUCH "${WORK_DIR}/npm-ci.stamp")
