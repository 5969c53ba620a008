// Stand-in for rcl_interfaces/msg/set_parameters_result.hpp (see tests/ros2_mock/README.md).
#pragma once
#include <string>

namespace rcl_interfaces::msg
{
struct SetParametersResult
{
  bool successful = false;
  std::string reason;
};
}  // namespace rcl_interfaces::msg
