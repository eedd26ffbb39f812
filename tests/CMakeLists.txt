# One Criterion executable per tests/test_*.c file; each of its Criterion tests
# is one CTest test, EXE/suite/test, found by tests/discover.cmake after the
# build (so a failure or a timeout names its test). Files whose tests run whole
# cases carry the label "slow"; unit tests the label "unit"
# (the sanitizer build runs the unit label only). "open": a reference the code
# does not meet yet (docs/physics-notes.md); excluded from scripts/test.sh.
# "valgrind": under valgrind, registered only in a build that valgrind can run
# (scripts/test.sh makes build-valgrind for it).
file(GLOB DEMSPH_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
foreach(src ${DEMSPH_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE demsph_core PkgConfig::CRITERION)
  target_compile_definitions(${name} PRIVATE
    DEMSPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    DEMSPH_BINARY="$<TARGET_FILE:demsph>")
  add_dependencies(${name} demsph)
  if(name STREQUAL "test_io_h5")
    # it also reads the files' stored types through HDF5 itself
    target_link_libraries(${name} PRIVATE PkgConfig::HDF5)
  endif()
  file(STRINGS ${src} is_slow REGEX "^// ctest-label: slow")
  file(STRINGS ${src} is_open REGEX "^// ctest-label: open")
  # The time guard of each test: against a hang, not a speed test (the
  # sanitizers make a run 6-25 times slower, and CI machines are slower than
  # a desk).
  if(is_open)
    set(label open)
    set(timeout 1500)
  elseif(is_slow)
    set(label slow)
    set(timeout 1500)
  else()
    set(label unit)
    if(DEMSPH_SANITIZE)
      set(timeout 1800)
    else()
      set(timeout 600)
    endif()
  endif()
  set(listed ${CMAKE_CURRENT_BINARY_DIR}/${name}_tests.cmake)
  # (relinked, and so listed again, when the discovery script changes)
  set_property(TARGET ${name} APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/discover.cmake)
  add_custom_command(TARGET ${name} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:${name}> -DEXE_NAME=${name} -DLABEL=${label}
            -DTIMEOUT=${timeout} -DOUT=${listed} -P ${CMAKE_CURRENT_SOURCE_DIR}/discover.cmake
    VERBATIM)
  # ctest reads the list when it runs; an executable not built yet shows as
  # one test that fails, with the label its tests would have
  set(include_file ${CMAKE_CURRENT_BINARY_DIR}/${name}_include.cmake)
  file(WRITE ${include_file}
    "if(EXISTS \"${listed}\")\n"
    "  include(\"${listed}\")\n"
    "else()\n"
    "  add_test(${name}_NOT_BUILT ${name}_NOT_BUILT)\n"
    "  set_tests_properties(${name}_NOT_BUILT PROPERTIES LABELS ${label})\n"
    "endif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${include_file})
endforeach()

# Coarse water dam break against Martin & Moyce (1952): front within 10 % for
# 0.5 <= T <= 3 (the validation script's own pass/fail, see validation/README.md).
add_test(NAME dambreak_water_coarse
  COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/validation/dambreak_water.py
          --demsph $<TARGET_FILE:demsph> --case ${CMAKE_SOURCE_DIR}/cases/dambreak-water.yaml
          --out ${CMAKE_BINARY_DIR}/dambreak-water-coarse
          --set fluid.dx=0.005 --set time.end=0.18 --set output.interval=0.005)
set_tests_properties(dambreak_water_coarse PROPERTIES LABELS "slow" TIMEOUT 1200)

# Angle of repose of poured heaps of glass beads within the range that Zhou,
# Xu, Yu & Zulli (2002), Powder Technol. 125, 45-54, report (20-30 degrees;
# validation/README.md): the mean of four heaps (seeds of the lattice jitter),
# since one heap is one sample of a chaotic pour (validation/repose.py). The
# script's own pass/fail.
add_test(NAME repose_heap
  COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/validation/repose.py
          --demsph $<TARGET_FILE:demsph> --case ${CMAKE_SOURCE_DIR}/cases/repose.yaml
          --out ${CMAKE_BINARY_DIR}/repose --seeds 1 2 3 4)
set_tests_properties(repose_heap PROPERTIES LABELS "slow" TIMEOUT 1500)

# The main job, short: the solid-liquid dam break to t = 0.15 s from its settled
# bed, through the validation script; passes if the run ends cleanly and the
# liquid front runs ahead of the bed toe (validation/README.md).
add_test(NAME dambreak_solid_liquid_short
  COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/validation/dambreak_solid_liquid.py
          --demsph $<TARGET_FILE:demsph> --case ${CMAKE_SOURCE_DIR}/cases/dambreak-solid-liquid.yaml
          --out ${CMAKE_BINARY_DIR}/dambreak-solid-liquid-short
          --set time.end=0.15 --set output.interval=0.01 --snapshots 0.05 0.1 0.15)
set_tests_properties(dambreak_solid_liquid_short PROPERTIES LABELS "slow" TIMEOUT 1200)

# A tiny coupled run (tests/cases/tiny.yaml: 324 particles, 9 grains, 8 steps
# with outputs) under valgrind: no invalid access, no use of uninitialised
# values, no leak. Only in a build without -march=native (valgrind 3.19 cannot
# decode AVX-512) and without the sanitizers (they do not run under valgrind).
# One thread: libgomp then starts no pool, and valgrind reports nothing of it,
# so no suppressions are needed (about 15 s).
find_program(VALGRIND_PROGRAM valgrind)
if(VALGRIND_PROGRAM AND NOT DEMSPH_NATIVE AND NOT DEMSPH_SANITIZE AND NOT DEMSPH_FUZZ)
  add_test(NAME valgrind_tiny
    COMMAND ${VALGRIND_PROGRAM} --error-exitcode=1 --leak-check=full -q
            $<TARGET_FILE:demsph> run ${CMAKE_SOURCE_DIR}/tests/cases/tiny.yaml -o ${CMAKE_BINARY_DIR}/valgrind-tiny)
  set_tests_properties(valgrind_tiny PROPERTIES LABELS "valgrind" TIMEOUT 300
                       ENVIRONMENT "OMP_NUM_THREADS=1;OMP_WAIT_POLICY=PASSIVE")
endif()
