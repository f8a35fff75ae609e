# A consumer of the installed sbms core, built with CMake (tests/consumer/run.sh):
#   cmake -S tests/consumer -B DIR -DCMAKE_PREFIX_PATH=<prefix> -DSBMS_MODEL_C=model.c
# consumer links sbms::core (double), consumer_float sbms::core_float (float: the
# definition SBMS_REAL_FLOAT comes from the imported target, nothing here sets it).
cmake_minimum_required(VERSION 3.13)
project(sbms_consumer LANGUAGES C)

find_package(sbms 0.1 CONFIG REQUIRED)

set(SBMS_MODEL_C "" CACHE FILEPATH "compiled-in model (python3 -m sbms_tools.model_c)")
if(NOT SBMS_MODEL_C)
  message(FATAL_ERROR "set SBMS_MODEL_C to the generated model's C file")
endif()

add_executable(consumer consumer.c "${SBMS_MODEL_C}")
target_link_libraries(consumer PRIVATE sbms::core)

add_executable(consumer_float consumer.c "${SBMS_MODEL_C}")
target_link_libraries(consumer_float PRIVATE sbms::core_float)

foreach(t consumer consumer_float)
  set_target_properties(${t} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  target_compile_options(${t} PRIVATE -pedantic -Wall -Wextra -Werror)
endforeach()
