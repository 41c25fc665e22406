// Reads GmclConfig's fields under their ROS parameter names (AMCL's where the concept is the same) from any
// key -> value source: the nodelet's private ROS namespace, or `name=value` pairs of the offline tools.
// The one table of parameter names; README.md documents each.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "gmcl_handoff/gmcl_config.h"

namespace gmcl_handoff {

// Where parameter values come from. Each get leaves *value unchanged when the name is not set.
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
  // Names given but never read by readGmclConfig (typos), after it ran.
  std::vector<std::string> unused() const;

 private:
  const std::string* find(const std::string& name) const;
  std::map<std::string, std::string> values_;
  mutable std::map<std::string, bool> read_;
  ErrorFn error_;
};

// Reads every filter parameter from `source` into `config` (fields not set keep their values). A value
// outside its range is reported through `error` and replaced by the default. Returns whether the filter
// should start with a global localization: global_localization_at_start, or no initial_pose_* given.
bool readGmclConfig(const ParameterSource& source, GmclConfig* config,
                    const std::function<void(const std::string&)>& error);

}  // namespace gmcl_handoff
