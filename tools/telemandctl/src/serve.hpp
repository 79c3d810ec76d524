// telemandctl serve: the Foxglove WebSocket live view (serve.cpp, docs/telemandctl.md "serve").
#pragma once

#include "common.hpp"

namespace telemandctl {

int cmd_serve(const Options& opt);

}  // namespace telemandctl
