# Writes generated/version.h at every build (not only at configure time), so
# that --version and run.log name the commit the program was built from, with
# "-dirty" when the tree had uncommitted changes. configure_file leaves the
# header alone when nothing changed: no rebuild then.
execute_process(COMMAND git rev-parse --short=12 HEAD
  WORKING_DIRECTORY ${SRC_DIR} OUTPUT_VARIABLE DEMSPH_GIT_HASH
  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE git_rc)
if(NOT git_rc EQUAL 0 OR NOT DEMSPH_GIT_HASH)
  set(DEMSPH_GIT_HASH "unknown")
else()
  execute_process(COMMAND git diff --quiet HEAD -- src CMakeLists.txt
    WORKING_DIRECTORY ${SRC_DIR} RESULT_VARIABLE dirty ERROR_QUIET)
  if(NOT dirty EQUAL 0)
    string(APPEND DEMSPH_GIT_HASH "-dirty")
  endif()
endif()
configure_file(${SRC_DIR}/src/version.h.in ${DST} @ONLY)
