#include "imavm/version.hpp"

namespace imavm {
/// The version the library was built as (compare with IMAVM_VERSION_STRING of the headers).
const char* library_version() noexcept { return IMAVM_VERSION_STRING; }
}  // namespace imavm
