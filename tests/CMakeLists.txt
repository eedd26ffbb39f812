# One Criterion executable per tests/test_*.c file, each registered with CTest.
# Tests that run whole cases carry the label "slow"; unit tests the label "unit"
# (the sanitizer build runs the unit label only).
file(GLOB DEMSPH_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
foreach(src ${DEMSPH_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE demsph_core PkgConfig::CRITERION)
  target_compile_definitions(${name} PRIVATE
    DEMSPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    DEMSPH_BINARY="$<TARGET_FILE:demsph>")
  add_dependencies(${name} demsph)
  add_test(NAME ${name} COMMAND ${name} --jobs 1 -q)
  file(STRINGS ${src} is_slow REGEX "^// ctest-label: slow")
  if(is_slow)
    set_tests_properties(${name} PROPERTIES LABELS "slow" TIMEOUT 1500)
  else()
    set_tests_properties(${name} PROPERTIES LABELS "unit" TIMEOUT 600)
  endif()
endforeach()
