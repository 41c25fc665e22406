// Where a node's or a tool's parameters come from: the nodelet's private ROS namespace
// (bim_map_server/ros_parameter_source.h) or `name=value` pairs of the offline tools and tests. The packages'
// config readers (GMCL, graph localizer) read their one table of parameter names through this interface.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

namespace bim_map_server {

// Each get leaves *value unchanged when the name is not set.
class ParameterSource {
 public:
  virtual ~ParameterSource() = default;
  virtual bool has(const std::string& name) const = 0;
  virtual void get(const std::string& name, bool* value) const = 0;
  virtual void get(const std::string& name, int* value) const = 0;
  virtual void get(const std::string& name, double* value) const = 0;
  virtual void get(const std::string& name, std::string* value) const = 0;
};

// `name=value` pairs (command lines, tests). Values that do not parse as the field's type are reported
// through `error` and leave the default.
class KeyValueSource : public ParameterSource {
 public:
  using ErrorFn = std::function<void(const std::string&)>;
  explicit KeyValueSource(std::map<std::string, std::string> values, ErrorFn error = nullptr);
  bool has(const std::string& name) const override;
  void get(const std::string& name, bool* value) const override;
  void get(const std::string& name, int* value) const override;
  void get(const std::string& name, double* value) const override;
  void get(const std::string& name, std::string* value) const override;
  // Names given but never read (typos), after the config reader ran.
  std::vector<std::string> unused() const;

  // Adds `name=value` (a command line's --set argument); false when it has no '=' or no name.
  static bool parseAssignment(const std::string& assignment, std::map<std::string, std::string>* values);

 private:
  const std::string* find(const std::string& name) const;
  std::map<std::string, std::string> values_;
  mutable std::map<std::string, bool> read_;
  ErrorFn error_;
};

}  // namespace bim_map_server
