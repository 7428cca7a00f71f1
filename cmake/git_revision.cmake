# Writes OUT (a C++ source) with the source tree's git revision, at every build: `git describe --always --dirty`
# of SRC, or "unknown (not a git checkout)". The file is rewritten only when the revision changes, so an
# unchanged tree recompiles nothing. Run as: cmake -DSRC=<source dir> -DOUT=<file> -P git_revision.cmake
execute_process(COMMAND git -C "${SRC}" describe --always --dirty --abbrev=12
                OUTPUT_VARIABLE revision OUTPUT_STRIP_TRAILING_WHITESPACE
                RESULT_VARIABLE status ERROR_QUIET)
if(NOT status EQUAL 0 OR revision STREQUAL "")
  set(revision "unknown (not a git checkout)")
endif()
set(text "// Generated at build time by cmake/git_revision.cmake.\n#include \"grainlab/build_info.hpp\"\nnamespace grainlab::build_info {\nconst char* const git_revision = \"${revision}\";\n}  // namespace grainlab::build_info\n")
if(EXISTS "${OUT}")
  file(READ "${OUT}" old)
else()
  set(old "")
endif()
if(NOT old STREQUAL text)
  file(WRITE "${OUT}" "${text}")
endif()
