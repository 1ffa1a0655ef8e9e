# Warnings live on a private interface target so that consumers of imavm::core do not inherit them.
add_library(imavm_warnings INTERFACE)
add_library(imavm::warnings ALIAS imavm_warnings)
target_compile_options(imavm_warnings INTERFACE
  $<$<COMPILE_LANG_AND_ID:CXX,GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Wunused -Woverloaded-virtual -Wconversion -Wsign-conversion -Wdouble-promotion>
  $<$<COMPILE_LANG_AND_ID:CXX,GNU>:-Wno-maybe-uninitialized>
  $<$<AND:$<BOOL:${IMAVM_WERROR}>,$<COMPILE_LANG_AND_ID:CXX,GNU,Clang>>:-Werror>)


# Tests and benchmarks: the standard set, without the conversion warnings that would make test
# code unreadable. The headers themselves are held to the strict set through the library's own
# translation units (src/instantiations.cpp instantiates all of them).
add_library(imavm_warnings_basic INTERFACE)
target_compile_options(imavm_warnings_basic INTERFACE
  $<$<COMPILE_LANG_AND_ID:CXX,GNU,Clang>:-Wall -Wextra -Wpedantic>
  $<$<COMPILE_LANG_AND_ID:CXX,GNU>:-Wno-maybe-uninitialized>
  $<$<AND:$<BOOL:${IMAVM_WERROR}>,$<COMPILE_LANG_AND_ID:CXX,GNU,Clang>>:-Werror>)
