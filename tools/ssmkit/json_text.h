// The JSON text of ssmkit's reports (snake_case keys, a "version" field): the helpers shared
// with ssm-host (common/json_text.h).
#pragma once

#include "common/json_text.h"

namespace ssmkit {

using ssmtools::json_array;
using ssmtools::json_number;
using ssmtools::json_string;

}  // namespace ssmkit
