# The libFuzzer harness of the case loader (configure with -DDEMSPH_FUZZ=ON
# and clang; scripts/fuzz.sh does both). The library is built with coverage
# hooks (fuzzer-no-link, top-level CMakeLists.txt); only this executable
# links libFuzzer's main.
add_executable(fuzz_case fuzz_case.c)
target_link_libraries(fuzz_case PRIVATE demsph_core)
target_link_options(fuzz_case PRIVATE -fsanitize=fuzzer)

# The STL reader behind `mesh:` (fuzz_case's cases name no existing file).
add_executable(fuzz_stl fuzz_stl.c)
target_link_libraries(fuzz_stl PRIVATE demsph_core)
target_link_options(fuzz_stl PRIVATE -fsanitize=fuzzer)

# What follows a valid case: sim_setup and the first steps (small cases only).
add_executable(fuzz_setup fuzz_setup.c)
target_link_libraries(fuzz_setup PRIVATE demsph_core)
target_link_options(fuzz_setup PRIVATE -fsanitize=fuzzer)
