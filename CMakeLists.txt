cmake_minimum_required(VERSION 3.20)
project(wm VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

option(WM_WERROR "Treat warnings as errors" OFF)
set(WM_SANITIZE "" CACHE STRING "Sanitizers to build with: address, undefined, or address,undefined")
option(WM_BUILD_TESTS "Build the doctest suite" ON)
option(WM_BUILD_BENCH "Build the benchmark program" ON)

# Every dependency is a Debian package (see .ci/run for the list).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(draco REQUIRED)
find_package(OpenMesh REQUIRED)
find_package(Boost 1.74 REQUIRED)          # header-only parts: Boost.Math erfc_inv
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)

# Bit-identical results on every machine: no fused multiply-add contraction behind our back.
add_compile_options(-ffp-contract=off)

set(WM_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(WM_WERROR)
  list(APPEND WM_WARNINGS -Werror)
endif()
if(WM_SANITIZE)
  add_compile_options(-fsanitize=${WM_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${WM_SANITIZE})
endif()
# libFuzzer targets of fuzz/ (clang only, a build folder of its own: CC=clang CXX=clang++
# cmake -B build-fuzz -DWM_FUZZ=ON -DWM_BUILD_TESTS=OFF -DWM_BUILD_BENCH=OFF; docs/reliability.md).
option(WM_FUZZ "Build the libFuzzer targets of fuzz/ with ASan and UBSan (clang)" OFF)
if(WM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "WM_FUZZ needs clang (libFuzzer): CXX=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- libwm ---------------------------------------------------------------
add_library(wm
  # core: the mesh model, errors, threads, random numbers
  libwm/src/core/error.cpp
  libwm/src/core/mesh.cpp
  libwm/src/core/threads.cpp
  libwm/src/core/random.cpp
  # io: one reader and writer per format family, the document, the .wmc stream
  libwm/src/io/format.cpp
  libwm/src/io/document.cpp
  libwm/src/io/text.cpp
  libwm/src/io/obj.cpp
  libwm/src/io/ply.cpp
  libwm/src/io/ply_rewrite.cpp
  libwm/src/io/off.cpp
  libwm/src/io/stl.cpp
  libwm/src/io/rewrite.cpp
  libwm/src/io/gltf/gltf.cpp
  libwm/src/io/gltf/asset.cpp
  libwm/src/io/gltf/draco.cpp
  libwm/src/io/gltf/rewrite.cpp
  libwm/src/io/wmc.cpp
  # method: the paper (pose, hierarchy, wavelet, keyed map, embedding, detection)
  libwm/src/method/normalize.cpp
  libwm/src/method/watermark.cpp
  libwm/src/method/hierarchy.cpp
  libwm/src/method/wavelet.cpp
  libwm/src/method/subdivide.cpp
  libwm/src/method/keymap.cpp
  libwm/src/method/embed.cpp
  libwm/src/method/detect.cpp
  # attack: position attacks, topology attacks
  libwm/src/attack/position.cpp
  libwm/src/attack/topology.cpp
  libwm/src/attack/simplify.cpp
  libwm/src/attack/draco.cpp
  libwm/src/attack/loop.cpp
  # compare: distortion metrics
  libwm/src/compare/compare.cpp
)
add_library(wm::wm ALIAS wm)
target_include_directories(wm PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/libwm/include>
  $<INSTALL_INTERFACE:include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/libwm/src)
target_compile_options(wm PRIVATE ${WM_WARNINGS})
target_compile_definitions(wm PRIVATE WM_VERSION="${PROJECT_VERSION}")
# Third-party headers are SYSTEM so that our -Werror does not judge them.
target_include_directories(wm SYSTEM PRIVATE ${OpenMesh_INCLUDE_DIRS} /usr/include/draco)
target_link_libraries(wm
  PUBLIC Eigen3::Eigen
  PRIVATE TBB::tbb nlohmann_json::nlohmann_json draco::draco PkgConfig::SODIUM Boost::headers)
target_link_libraries(wm PRIVATE OpenMeshCore OpenMeshTools)  # simplify, Loop (attack/simplify.cpp, attack/loop.cpp)

# ---- tools ---------------------------------------------------------------
add_library(wm_cli STATIC tools/cli.cpp)
target_include_directories(wm_cli PUBLIC tools)
target_link_libraries(wm_cli PUBLIC wm CLI11::CLI11)
target_compile_options(wm_cli PRIVATE ${WM_WARNINGS})
target_compile_definitions(wm_cli PUBLIC WM_VERSION="${PROJECT_VERSION}")

set(WM_TOOLS wm-normalize wm-analyze wm-synthesize wm-embed wm-detect wm-attack wm-compare)
foreach(tool ${WM_TOOLS})
  add_executable(${tool} tools/${tool}.cpp)
  target_link_libraries(${tool} PRIVATE wm_cli)
  target_compile_options(${tool} PRIVATE ${WM_WARNINGS})
endforeach()
install(TARGETS wm ${WM_TOOLS} EXPORT wmTargets)
install(DIRECTORY libwm/include/wm DESTINATION include)
install(EXPORT wmTargets NAMESPACE wm:: DESTINATION lib/cmake/wm)

# ---- tests ---------------------------------------------------------------
# One doctest executable per area, so that the areas build and fail independently.
if(WM_BUILD_TESTS)
  enable_testing()
  find_package(doctest REQUIRED)
  include(${doctest_DIR}/doctest.cmake)
  add_library(wm_test_support STATIC tests/main.cpp tests/test_support.cpp)
  target_include_directories(wm_test_support PUBLIC tests libwm/src)
  target_link_libraries(wm_test_support PUBLIC wm doctest::doctest nlohmann_json::nlohmann_json)
  target_compile_definitions(wm_test_support PUBLIC
    WM_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    WM_SHARED_DATA="${CMAKE_CURRENT_SOURCE_DIR}/../shared/data"
    WM_TOOL_DIR="${CMAKE_CURRENT_BINARY_DIR}")
  target_compile_options(wm_test_support PRIVATE ${WM_WARNINGS})
  function(wm_add_test name)
    add_executable(${name} tests/${name}.cpp ${ARGN})
    target_link_libraries(${name} PRIVATE wm_test_support)
    target_compile_options(${name} PRIVATE ${WM_WARNINGS})
    doctest_discover_tests(${name} PROPERTIES LABELS ${name})  # ctest -L/-LE by executable
  endfunction()
  wm_add_test(test_mesh)
  wm_add_test(test_io_formats)
  wm_add_test(test_io_gltf)
  wm_add_test(test_wmc)
  wm_add_test(test_normalize)
  wm_add_test(test_watermark)
  wm_add_test(test_tools)
  wm_add_test(test_hierarchy)
  wm_add_test(test_wavelet)
  wm_add_test(test_keymap)
  wm_add_test(test_detect)
  wm_add_test(test_attack)
  wm_add_test(test_rewrite)
  wm_add_test(test_compare)
  wm_add_test(test_bulk)
  wm_add_test(test_experiments)
  add_dependencies(test_attack wm-attack wm-normalize)  # they run the programs
  add_dependencies(test_compare wm-attack wm-compare)
  add_dependencies(test_rewrite wm-attack)
  add_dependencies(test_tools ${WM_TOOLS})  # it runs the programs
  add_dependencies(test_bulk ${WM_TOOLS})  # it runs the programs and the npm glTF tools
  target_link_libraries(test_tools PRIVATE draco::draco)  # it makes a Draco file
  target_include_directories(test_tools SYSTEM PRIVATE /usr/include/draco)
  # Golden compatibility: files marked by 0.1.0 detected with the same figures (tests/golden/).
  wm_add_test(test_golden)
  add_dependencies(test_golden wm-detect)
endif()

# ---- fuzz targets (WM_FUZZ) -------------------------------------------------
if(WM_FUZZ)
  add_subdirectory(fuzz)
endif()

# ---- benchmark -----------------------------------------------------------
if(WM_BUILD_BENCH)
  add_executable(wm-bench bench/wm-bench.cpp)
  target_link_libraries(wm-bench PRIVATE wm)
  target_compile_options(wm-bench PRIVATE ${WM_WARNINGS})
endif()
