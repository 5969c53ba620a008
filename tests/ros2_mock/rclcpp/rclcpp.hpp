// Stand-in for rclcpp/rclcpp.hpp (see tests/ros2_mock/README.md): the API the generated
// node uses, recording what the node does.
#pragma once

#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "rcl_interfaces/msg/parameter_descriptor.hpp"
#include "rcl_interfaces/msg/set_parameters_result.hpp"
#include "std_msgs/msg/float64.hpp"
#include "std_msgs/msg/float64_multi_array.hpp"

namespace rclcpp
{

enum class ParameterType { PARAMETER_NOT_SET, PARAMETER_BOOL, PARAMETER_INTEGER, PARAMETER_DOUBLE, PARAMETER_STRING };

class Parameter
{
public:
  Parameter(std::string name, double value)
  : name_(std::move(name)), type_(ParameterType::PARAMETER_DOUBLE), value_(value) {}
  Parameter(std::string name, int value)
  : name_(std::move(name)), type_(ParameterType::PARAMETER_INTEGER), value_(value) {}
  const std::string & get_name() const {return name_;}
  ParameterType get_type() const {return type_;}
  double as_double() const
  {
    if (type_ != ParameterType::PARAMETER_DOUBLE) {throw std::runtime_error("not a double");}
    return value_;
  }

private:
  std::string name_;
  ParameterType type_;
  double value_;
};

class NodeOptions {};

class Duration
{
public:
  explicit Duration(double s) : s_(s) {}
  double seconds() const {return s_;}

private:
  double s_;
};

class Time
{
public:
  Time() = default;
  explicit Time(double s) : s_(s) {}
  Duration operator-(const Time & other) const {return Duration(s_ - other.s_);}
  double seconds() const {return s_;}

private:
  double s_ = 0.0;
};

class Clock {};

class Logger {};

namespace node_interfaces
{
struct OnSetParametersCallbackHandle
{
  using SharedPtr = std::shared_ptr<OnSetParametersCallbackHandle>;
  std::function<rcl_interfaces::msg::SetParametersResult(const std::vector<Parameter> &)> callback;
};
}  // namespace node_interfaces

template<typename MessageT>
class Publisher
{
public:
  using SharedPtr = std::shared_ptr<Publisher<MessageT>>;
  void publish(const MessageT & msg) {last = msg; ++count;}
  MessageT last{};
  int count = 0;
};

template<typename MessageT>
class Subscription
{
public:
  using SharedPtr = std::shared_ptr<Subscription<MessageT>>;
  std::function<void(const MessageT &)> callback;
};

/// What the test reads and drives.
struct Recorder
{
  std::map<std::string, rcl_interfaces::msg::ParameterDescriptor> declared;
  std::map<std::string, double> values;
  std::map<std::string, std::shared_ptr<Subscription<std_msgs::msg::Float64MultiArray>>> subscriptions;
  std::map<std::string, std::shared_ptr<Publisher<std_msgs::msg::Float64>>> publishers;
  std::map<std::string, std::shared_ptr<Publisher<std_msgs::msg::Float64MultiArray>>> array_publishers;
  std::vector<node_interfaces::OnSetParametersCallbackHandle::SharedPtr> parameter_callbacks;
  double clock_seconds = 0.0;
  int warnings = 0;
};

inline Recorder & recorder()
{
  static Recorder r;
  return r;
}

class Node
{
public:
  Node(const std::string & name, const NodeOptions & options) : name_(name) {(void)options;}
  virtual ~Node() = default;

  template<typename T>
  T declare_parameter(
    const std::string & name, const T & default_value,
    const rcl_interfaces::msg::ParameterDescriptor & descriptor)
  {
    static_assert(std::is_same<T, double>::value, "the stand-in supports double parameters");
    if (recorder().declared.count(name) != 0) {throw std::runtime_error("declared twice: " + name);}
    recorder().declared[name] = descriptor;
    recorder().values[name] = default_value;
    return default_value;
  }

  template<typename CallbackT>
  node_interfaces::OnSetParametersCallbackHandle::SharedPtr add_on_set_parameters_callback(CallbackT callback)
  {
    auto handle = std::make_shared<node_interfaces::OnSetParametersCallbackHandle>();
    handle->callback = callback;
    recorder().parameter_callbacks.push_back(handle);
    return handle;
  }

  template<typename MessageT>
  typename Publisher<MessageT>::SharedPtr create_publisher(const std::string & topic, int depth)
  {
    static_assert(
      std::is_same<MessageT, std_msgs::msg::Float64>::value ||
      std::is_same<MessageT, std_msgs::msg::Float64MultiArray>::value,
      "the stand-in publishes Float64 and Float64MultiArray");
    (void)depth;
    auto p = std::make_shared<Publisher<MessageT>>();
    record(topic, p);
    return p;
  }

  template<typename MessageT, typename CallbackT>
  typename Subscription<MessageT>::SharedPtr create_subscription(
    const std::string & topic, int depth, CallbackT callback)
  {
    static_assert(
      std::is_same<MessageT, std_msgs::msg::Float64MultiArray>::value,
      "the stand-in subscribes to Float64MultiArray");
    (void)depth;
    auto s = std::make_shared<Subscription<MessageT>>();
    s->callback = callback;
    recorder().subscriptions[topic] = s;
    return s;
  }

  Time now() const {return Time(recorder().clock_seconds);}
  Logger get_logger() const {return Logger();}
  std::shared_ptr<Clock> get_clock() const {return std::make_shared<Clock>();}
  const std::string & get_name() const {return name_;}

private:
  void record(const std::string & topic, std::shared_ptr<Publisher<std_msgs::msg::Float64>> p)
  {
    recorder().publishers[topic] = p;
  }
  void record(
    const std::string & topic, std::shared_ptr<Publisher<std_msgs::msg::Float64MultiArray>> p)
  {
    recorder().array_publishers[topic] = p;
  }

  std::string name_;
};

inline void init(int argc, char ** argv) {(void)argc; (void)argv;}
inline void spin(const std::shared_ptr<Node> & node) {(void)node;}
inline void shutdown() {}

/// Sets parameters the way `ros2 param set` does: through the callbacks.
inline rcl_interfaces::msg::SetParametersResult set_parameters(const std::vector<Parameter> & parameters)
{
  rcl_interfaces::msg::SetParametersResult result;
  result.successful = true;
  for (const auto & handle : recorder().parameter_callbacks) {
    result = handle->callback(parameters);
    if (!result.successful) {
      return result;
    }
  }
  for (const auto & p : parameters) {
    if (p.get_type() == ParameterType::PARAMETER_DOUBLE) {
      recorder().values[p.get_name()] = p.as_double();
    }
  }
  return result;
}

}  // namespace rclcpp

#define RCLCPP_WARN_THROTTLE(logger, clock, ms, ...) \
  do { \
    (void)(logger); (void)(clock); (void)(ms); \
    std::fprintf(stderr, __VA_ARGS__); std::fprintf(stderr, "\n"); \
    ++rclcpp::recorder().warnings; \
  } while (0)
