# The recipe of fuzzy_ml's shipped rule file and parameters (controller/tuning/tune_fuzzy_ml.sh): a
# program on top of the simulation core (it runs trips), built beside the controller it tunes.
find_package(NLopt CONFIG REQUIRED)
add_executable(tune_fuzzy_ml tune_fuzzy_ml.cpp)
target_link_libraries(tune_fuzzy_ml PRIVATE phevsim::sim NLopt::nlopt)
target_compile_definitions(tune_fuzzy_ml PRIVATE PHEVSIM_SOURCE_DIR="${PHEVSIM_SOURCE_DIR}")
