// Instantiates every class template of the core for double, so that building libimavm compiles
// (and warns on) all of the header code, not only the parts the tests happen to use.
#include "imavm/imavm.hpp"

namespace imavm {
template class LeaderController<double>;
template class FollowerController<double>;
template class VelocityTracker<double>;
template class Anftsmc<double>;
template class SmithPredictor<double>;
template class DampingInjection<double>;
template class PassivityObserver<double>;
template class StagnationMonitor<double>;
template class EscapeSupervisor<double>;
}  // namespace imavm
