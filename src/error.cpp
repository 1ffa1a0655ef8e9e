// Anchors the Error vtable in the library.
#include "imavm/error.hpp"
