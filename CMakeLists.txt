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
# The format test needs clang-format-14 (scripts/setup.sh --tests installs it): on by default where it is.
find_program(WM_CLANG_FORMAT clang-format-14)
if(WM_CLANG_FORMAT)
  set(WM_FORMAT_CHECK_DEFAULT ON)
else()
  set(WM_FORMAT_CHECK_DEFAULT OFF)
endif()
option(WM_FORMAT_CHECK "A test checks that the sources are formatted as .clang-format says (scripts/check_format.sh)"
       ${WM_FORMAT_CHECK_DEFAULT})

# Every dependency is a Debian package (see .ci/run for the list).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(draco REQUIRED)
find_package(meshoptimizer REQUIRED)    # EXT_meshopt_compression (Debian libmeshoptimizer-dev)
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
  if(WM_SANITIZE MATCHES "undefined")
    # Every UBSan report aborts (a test or a tool then fails), not only a message on stderr.
    add_compile_options(-fno-sanitize-recover=undefined)
    add_link_options(-fno-sanitize-recover=undefined)
  endif()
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
  libwm/src/io/weld.cpp
  libwm/src/io/rewrite.cpp
  libwm/src/io/gltf/gltf.cpp
  libwm/src/io/gltf/asset.cpp
  libwm/src/io/gltf/draco.cpp
  libwm/src/io/gltf/meshopt.cpp
  libwm/src/io/gltf/rewrite.cpp
  libwm/src/io/wmc.cpp
  # method: the paper (pose, hierarchy, wavelet, keyed map, embedding, detection)
  libwm/src/method/normalize.cpp
  libwm/src/method/base_frame.cpp
  libwm/src/method/watermark.cpp
  libwm/src/method/hierarchy.cpp
  libwm/src/method/wavelet.cpp
  libwm/src/method/subdivide.cpp
  libwm/src/method/keymap.cpp
  libwm/src/method/embed.cpp
  libwm/src/method/detect.cpp
  # method/remesh: any triangle mesh to a semi-regular one (wm/remesh.hpp, docs/remesh.md)
  libwm/src/method/remesh/features.cpp
  libwm/src/method/remesh/simplify.cpp
  libwm/src/method/remesh/map.cpp
  libwm/src/method/remesh/smooth.cpp
  libwm/src/method/remesh/remesh.cpp
  libwm/src/method/pipeline.cpp    # the recipes: pose step, whole embedding (wm/pipeline.hpp)
  libwm/src/method/reference.cpp      # reference detection: ICP alignment, resampling on REF
  libwm/src/method/residual.cpp
  # attack: position attacks, topology attacks
  libwm/src/attack/position.cpp
  libwm/src/attack/topology.cpp
  libwm/src/attack/simplify.cpp
  libwm/src/attack/draco.cpp
  libwm/src/attack/loop.cpp
  libwm/src/attack/sqrt3.cpp
  # compare: distortion metrics
  libwm/src/compare/compare.cpp
  libwm/src/compare/bvh.cpp          # the one closest-point BVH (compare metrics, reference detection)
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
  PRIVATE Eigen3::Eigen TBB::tbb nlohmann_json::nlohmann_json draco::draco meshoptimizer::meshoptimizer
          PkgConfig::SODIUM Boost::headers)
target_link_libraries(wm PRIVATE OpenMeshCore OpenMeshTools)  # simplify, Loop (attack/simplify.cpp, attack/loop.cpp)

# ---- tools ---------------------------------------------------------------
add_library(wm_cli STATIC tools/cli.cpp tools/cli_session.cpp tools/cli_output.cpp tools/cli_doc.cpp)
target_include_directories(wm_cli PUBLIC tools)
target_link_libraries(wm_cli PUBLIC wm CLI11::CLI11)
target_compile_options(wm_cli PRIVATE ${WM_WARNINGS})
target_compile_definitions(wm_cli PUBLIC WM_VERSION="${PROJECT_VERSION}")

set(WM_TOOLS wm-normalize wm-analyze wm-synthesize wm-embed wm-detect wm-attack wm-compare wm-remesh)
foreach(tool ${WM_TOOLS})
  add_executable(${tool} tools/${tool}.cpp)
  target_link_libraries(${tool} PRIVATE wm_cli)
  target_compile_options(${tool} PRIVATE ${WM_WARNINGS})
endforeach()
# ---- install: the tools, the library and its CMake package --------------------------------
# find_package(wm CONFIG) then target_link_libraries(app wm::wm): wmConfig.cmake finds the
# dependencies that the static library carries for its consumer (cmake/wmConfig.cmake.in).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set_target_properties(wm PROPERTIES EXPORT_NAME wm)
install(TARGETS wm EXPORT wmTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS ${WM_TOOLS} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY libwm/include/wm DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(WM_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/wm)
install(EXPORT wmTargets NAMESPACE wm:: DESTINATION ${WM_CMAKE_DIR})
configure_package_config_file(cmake/wmConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/wmConfig.cmake
                              INSTALL_DESTINATION ${WM_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/wmConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/wmConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/wmConfigVersion.cmake
        DESTINATION ${WM_CMAKE_DIR})
# Man pages (section 1) and bash/zsh completions, generated by each tool from the source of its
# --help (`TOOL --generate man|bash|zsh`), installed with the tools.
set(WM_TOOL_DOCS)
foreach(tool ${WM_TOOLS})
  set(doc_dir ${CMAKE_CURRENT_BINARY_DIR}/share)
  add_custom_command(
    OUTPUT ${doc_dir}/man/man1/${tool}.1 ${doc_dir}/bash-completion/completions/${tool} ${doc_dir}/zsh/site-functions/_${tool}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${doc_dir}/man/man1 ${doc_dir}/bash-completion/completions ${doc_dir}/zsh/site-functions
    COMMAND sh -c "\"$1\" --generate man > \"$2\" && \"$1\" --generate bash > \"$3\" && \"$1\" --generate zsh > \"$4\""
            sh $<TARGET_FILE:${tool}> ${doc_dir}/man/man1/${tool}.1 ${doc_dir}/bash-completion/completions/${tool}
            ${doc_dir}/zsh/site-functions/_${tool}
    DEPENDS ${tool}
    COMMENT "Man page and completions of ${tool}"
    VERBATIM)
  list(APPEND WM_TOOL_DOCS ${doc_dir}/man/man1/${tool}.1 ${doc_dir}/bash-completion/completions/${tool}
       ${doc_dir}/zsh/site-functions/_${tool})
  install(FILES ${doc_dir}/man/man1/${tool}.1 DESTINATION share/man/man1)
  install(FILES ${doc_dir}/bash-completion/completions/${tool} DESTINATION share/bash-completion/completions)
  install(FILES ${doc_dir}/zsh/site-functions/_${tool} DESTINATION share/zsh/site-functions)
endforeach()
add_custom_target(wm_tool_docs ALL DEPENDS ${WM_TOOL_DOCS})

# ---- tests ---------------------------------------------------------------
# One doctest executable per area, so that the areas build and fail independently.
if(WM_BUILD_TESTS)
  enable_testing()
  find_package(doctest REQUIRED)
  include(${doctest_DIR}/doctest.cmake)
  add_library(wm_test_support STATIC tests/main.cpp tests/test_support.cpp)
  target_include_directories(wm_test_support PUBLIC tests libwm/src)
  target_link_libraries(wm_test_support PUBLIC wm doctest::doctest nlohmann_json::nlohmann_json Eigen3::Eigen)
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
  wm_add_test(test_io_gltf tests/tinygltf_probe.cpp)  # tinygltf: the evidence of docs/gltf.md
  target_link_libraries(test_io_gltf PRIVATE meshoptimizer::meshoptimizer)  # builds meshopt test data
  wm_add_test(test_wmc)
  wm_add_test(test_normalize)
  wm_add_test(test_symmetry)  # continuous symmetries: the base frame (docs/normalize.md)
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
  wm_add_test(test_remesh)
  add_dependencies(test_remesh wm-remesh wm-analyze wm-embed wm-detect wm-compare)  # it runs the programs
  # A consumer project (examples/consumer) built against the installed package.
  add_test(NAME "package: examples/consumer builds against find_package(wm CONFIG) and marks a mesh"
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/consumer_test.sh ${CMAKE_CURRENT_BINARY_DIR}
                   ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties("package: examples/consumer builds against find_package(wm CONFIG) and marks a mesh"
                       PROPERTIES RUN_SERIAL TRUE LABELS package)
  # ctest learns doctest's case names as a CMake list: a ';' in a name splits it, and the halves
  # match no case, so the case would never run (and pass). None may have one.
  add_test(NAME "structure: no test case name holds a semicolon"
           COMMAND sh -c "! grep -n 'TEST_CASE(\"[^\"]*;' ${CMAKE_CURRENT_SOURCE_DIR}/tests/*.cpp")
  # No function in libwm/, tools/ or bench/ over 120 lines (a long function reads as named steps).
  add_test(NAME "structure: no function over 120 lines"
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/function_lengths.py --max 120
                   ${CMAKE_CURRENT_SOURCE_DIR}/libwm ${CMAKE_CURRENT_SOURCE_DIR}/tools ${CMAKE_CURRENT_SOURCE_DIR}/bench)
  # Formatting against .clang-format (scripts/check_format.sh; --fix formats in place).
  if(WM_FORMAT_CHECK)
    add_test(NAME "structure: sources formatted as .clang-format says"
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_format.sh)
    set_tests_properties("structure: sources formatted as .clang-format says" PROPERTIES LABELS format)
  endif()
  # The benchmark script (bench/run.py, docs/benchmarks.md) in its quick form: every row runs and
  # the table is well formed; no speed is asserted.
  add_test(NAME "bench: bench/run.py --quick runs every row and writes a well-formed table"
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/bench/run.py --quick --build ${CMAKE_CURRENT_BINARY_DIR}
                   --cache ${CMAKE_CURRENT_BINARY_DIR}/bench-cache --data ${CMAKE_CURRENT_SOURCE_DIR}/../shared/data
                   --output ${CMAKE_CURRENT_BINARY_DIR}/bench-quick.md)
  set_tests_properties("bench: bench/run.py --quick runs every row and writes a well-formed table"
                       PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS bench)
  wm_add_test(test_reference)
  add_dependencies(test_reference wm-embed wm-attack wm-detect)  # it runs the programs
  add_dependencies(test_attack wm-attack wm-normalize)  # they run the programs
  add_dependencies(test_compare wm-attack wm-compare)
  add_dependencies(test_rewrite wm-attack wm-embed wm-detect)  # wm-embed, wm-detect: a prepared Draco asset marked and detected
  add_dependencies(test_tools ${WM_TOOLS} wm_tool_docs)  # it runs the programs, reads the pages
  add_dependencies(test_io_gltf wm-embed wm-detect)  # the EXT_meshopt_compression cases mark and detect
  add_dependencies(test_bulk ${WM_TOOLS})  # it runs the programs and the npm glTF tools
  target_link_libraries(test_tools PRIVATE draco::draco)  # it makes a Draco file
  target_include_directories(test_tools SYSTEM PRIVATE /usr/include/draco)

  # The cluster pipeline (pipelines/slurm/, docs/cluster.md) as Slurm job arrays on a real
  # one-node cluster that the test starts on localhost and stops at its end; it runs the built
  # tools. Skipped (exit 77) only where slurm-wlm or munge is not installed (scripts/setup.sh).
  add_test(NAME slurm_cluster
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_slurm.sh ${CMAKE_CURRENT_SOURCE_DIR}
                   $<TARGET_FILE_DIR:wm-embed>)
  set_tests_properties(slurm_cluster PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 LABELS slurm)
  # Golden compatibility: files marked by 0.1.0 detected with the same figures (tests/golden/).
  wm_add_test(test_golden)
  add_dependencies(test_golden wm-detect)
  # Faults (docs/reliability.md): the fuzz regressions replayed with the fuzz targets' code,
  # concurrent writers of one .gltf, peak memory of the readers and the tools.
  wm_add_test(test_faults)
  target_include_directories(test_faults PRIVATE fuzz)
  add_dependencies(test_faults wm-attack wm-embed wm-analyze)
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
  target_compile_definitions(wm-bench PRIVATE WM_VERSION="${PROJECT_VERSION}")
  if(WM_BUILD_TESTS)
    add_dependencies(test_tools wm-bench)  # it runs wm-bench --version
  endif()
endif()
