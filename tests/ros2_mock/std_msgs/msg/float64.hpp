// Stand-in for std_msgs/msg/float64.hpp (see tests/ros2_mock/README.md).
#pragma once

namespace std_msgs::msg
{
struct Float64
{
  double data = 0.0;
};
}  // namespace std_msgs::msg
