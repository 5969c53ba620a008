// Stand-in for std_msgs/msg/float64_multi_array.hpp (see tests/ros2_mock/README.md).
#pragma once
#include <vector>

namespace std_msgs::msg
{
struct Float64MultiArray
{
  std::vector<double> data;
};
}  // namespace std_msgs::msg
