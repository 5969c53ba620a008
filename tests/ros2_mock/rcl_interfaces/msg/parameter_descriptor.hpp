// Stand-in for rcl_interfaces/msg/parameter_descriptor.hpp (see tests/ros2_mock/README.md).
#pragma once
#include <string>

namespace rcl_interfaces::msg
{
struct ParameterDescriptor
{
  std::string name;
  std::string description;
  bool read_only = false;
  bool dynamic_typing = false;
};
}  // namespace rcl_interfaces::msg
