# The compiled CLIK core, clik_pin._core (see docs/core.md).
#
# Pinocchio comes from the `pin` wheel: its headers and libraries lie under
# site-packages/cmeel.prefix. Its CMake package is not used, because it asks for urdfdom_headers,
# which no wheel ships; the core compiles against the include folder and links
# libpinocchio_default directly. Eigen and Boost headers lie in the same prefix.
cmake_minimum_required(VERSION 3.18)
project(clik_pin_core LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
find_package(nanobind CONFIG REQUIRED)

# Where the pin wheel put Pinocchio, and which pin it is (the run-time check compares it).
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import importlib.metadata as m; print(m.distribution('libpinocchio').locate_file('cmeel.prefix')); print(m.version('pin'))"
  OUTPUT_VARIABLE _pin_info OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
string(REPLACE "\n" ";" _pin_info "${_pin_info}")
list(GET _pin_info 0 CMEEL_PREFIX)
list(GET _pin_info 1 PIN_VERSION)
message(STATUS "Pinocchio from the pin ${PIN_VERSION} wheel: ${CMEEL_PREFIX}")

find_library(PINOCCHIO_LIBRARY pinocchio_default PATHS "${CMEEL_PREFIX}/lib" NO_DEFAULT_PATH REQUIRED)
# pin's boost.python, shared with pin's bindings: its converter registry finds the
# pinocchio::Model inside a pin.Model object (pinocchio_objects.cpp).
find_library(BOOST_PYTHON_LIBRARY "boost_python${Python_VERSION_MAJOR}${Python_VERSION_MINOR}"
  PATHS "${CMEEL_PREFIX}/lib" NO_DEFAULT_PATH REQUIRED)
find_library(BOOST_SERIALIZATION_LIBRARY boost_serialization PATHS "${CMEEL_PREFIX}/lib" NO_DEFAULT_PATH REQUIRED)

# One unit per concept, each compiled once and in parallel with the others: the tasks, the
# inverses and the law's derivatives in units of their own (their headers only declare them); the
# integrators, solvers, limits and run loop in solver.cpp, Theorem 1 in theorem1.cpp; the bindings
# need no Pinocchio algorithm (solver.hpp); the model's deserialization (Boost serialization) is
# in model.cpp. Each unit instantiates its own Eigen products and decompositions, so a unit more
# is CPU more: splitting solver.cpp further made the build slower on two cores.
nanobind_add_module(_core NB_STATIC NOMINSIZE
  src/clik_core/bindings.cpp
  src/clik_core/solver.cpp
  src/clik_core/tasks.cpp
  src/clik_core/inverse.cpp
  src/clik_core/law.cpp
  src/clik_core/theorem1.cpp
  src/clik_core/model.cpp
  src/clik_core/pinocchio_objects.cpp)
target_include_directories(_core SYSTEM PRIVATE "${CMEEL_PREFIX}/include" "${CMEEL_PREFIX}/include/eigen3")
target_include_directories(_core PRIVATE src)
# Pinocchio's and Eigen's headers parsed once for all units, not once per unit (precompiled.hpp).
target_precompile_headers(_core PRIVATE src/clik_core/precompiled.hpp)
target_compile_definitions(_core PRIVATE
  # what pinocchio's own CMake target would set; the template instantiation flag makes the
  # core use the instances compiled into libpinocchio_default (shorter compile)
  PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION
  BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30 BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS
  BOOST_FUSION_INVOKE_MAX_ARITY=12
  CLIK_PIN_PINOCCHIO_VERSION="${PIN_VERSION}")
# -ffp-contract=off: no fused multiply-adds, so the core rounds exactly like numpy (equality tests)
target_compile_options(_core PRIVATE -O2 -Wall -Wextra -ffp-contract=off)
target_link_libraries(_core PRIVATE "${PINOCCHIO_LIBRARY}" "${BOOST_SERIALIZATION_LIBRARY}" "${BOOST_PYTHON_LIBRARY}")
# The wheel's libraries sit next to the package: site-packages/cmeel.prefix/lib.
set_target_properties(_core PROPERTIES INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib" BUILD_WITH_INSTALL_RPATH ON)

configure_file(src/clik_core/_core_build.py.in "${CMAKE_CURRENT_BINARY_DIR}/_core_build.py" @ONLY)
install(TARGETS _core LIBRARY DESTINATION clik_pin)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/_core_build.py" DESTINATION clik_pin)
install(FILES urdf/elbow3r.urdf DESTINATION clik_pin/data)
