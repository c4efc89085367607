# HFRAC: LAMMPS plugin package for hydraulic fracturing of brittle rock.
# Builds hfracplugin.so against the LAMMPS source headers and an installed shared liblammps.
# Normally driven by ./hfrac setup, which passes LAMMPS_SOURCE_DIR and LAMMPS_PREFIX.
cmake_minimum_required(VERSION 3.16)
project(hfrac VERSION 0.1 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

set(LAMMPS_SOURCE_DIR "" CACHE PATH "LAMMPS src/ folder (headers)")
set(LAMMPS_PREFIX "" CACHE PATH "install prefix of a shared LAMMPS build")
if(NOT EXISTS "${LAMMPS_SOURCE_DIR}/lammps.h")
  message(FATAL_ERROR "LAMMPS_SOURCE_DIR must point to the LAMMPS src/ folder; run ./hfrac setup")
endif()
find_library(LAMMPS_LIBRARY NAMES lammps PATHS ${LAMMPS_PREFIX}/lib ${LAMMPS_PREFIX}/lib64 NO_DEFAULT_PATH)
if(NOT LAMMPS_LIBRARY)
  message(FATAL_ERROR "liblammps not found under ${LAMMPS_PREFIX}")
endif()

set(MPI_CXX_SKIP_MPICXX TRUE)
find_package(MPI REQUIRED COMPONENTS CXX)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
option(HFRAC_HYPRE "build fix hfrac/flow with hypre (when found)" ON)
if(HFRAC_HYPRE)
  find_package(HYPRE)
endif()

add_library(lammps_iface INTERFACE)
target_include_directories(lammps_iface INTERFACE ${LAMMPS_SOURCE_DIR})
target_compile_definitions(lammps_iface INTERFACE LAMMPS_SMALLBIG)
target_link_libraries(lammps_iface INTERFACE ${LAMMPS_LIBRARY} MPI::MPI_CXX)

file(GLOB HFRAC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/HFRAC/*.cpp)
if(NOT HYPRE_FOUND)
  list(FILTER HFRAC_SOURCES EXCLUDE REGEX ".*_hypre\\.cpp$")
  message(STATUS "hypre not used: HFRAC builds without the flow solver")
endif()
add_library(hfracplugin MODULE ${HFRAC_SOURCES})
target_link_libraries(hfracplugin PRIVATE lammps_iface Eigen3::Eigen)
target_compile_options(hfracplugin PRIVATE -Wall -Wextra -Wno-unused-parameter)
if(HYPRE_FOUND)
  target_compile_definitions(hfracplugin PRIVATE HFRAC_HAVE_HYPRE)
  target_link_libraries(hfracplugin PRIVATE HYPRE::HYPRE)
endif()
set_target_properties(hfracplugin PROPERTIES PREFIX "" SUFFIX ".so"
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

enable_testing()
add_subdirectory(unittest)
