#include "bim_map_server/parameter_source.h"

#include <cerrno>
#include <cstdint>
#include <cstdlib>

namespace bim_map_server {

KeyValueSource::KeyValueSource(std::map<std::string, std::string> values, ErrorFn error)
    : values_(std::move(values)), error_(std::move(error)) {}

bool KeyValueSource::has(const std::string& name) const { return values_.count(name) > 0; }

const std::string* KeyValueSource::find(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end()) return nullptr;
  read_[name] = true;
  return &it->second;
}

void KeyValueSource::get(const std::string& name, bool* value) const {
  const std::string* s = find(name);
  if (!s) return;
  if (*s == "true" || *s == "1" || *s == "True") *value = true;
  else if (*s == "false" || *s == "0" || *s == "False") *value = false;
  else if (error_) error_("parameter " + name + " = '" + *s + "' is not a bool (true / false)");
}

void KeyValueSource::get(const std::string& name, int* value) const {
  const std::string* s = find(name);
  if (!s) return;
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s->c_str(), &end, 10);
  if (s->empty() || *end != '\0' || errno || v < INT32_MIN || v > INT32_MAX) {
    if (error_) error_("parameter " + name + " = '" + *s + "' is not an integer");
    return;
  }
  *value = static_cast<int>(v);
}

void KeyValueSource::get(const std::string& name, double* value) const {
  const std::string* s = find(name);
  if (!s) return;
  char* end = nullptr;
  const double v = std::strtod(s->c_str(), &end);
  if (s->empty() || *end != '\0') {
    if (error_) error_("parameter " + name + " = '" + *s + "' is not a number");
    return;
  }
  *value = v;
}

void KeyValueSource::get(const std::string& name, std::string* value) const {
  if (const std::string* s = find(name)) *value = *s;
}

std::vector<std::string> KeyValueSource::unused() const {
  std::vector<std::string> out;
  for (const auto& kv : values_)
    if (!read_.count(kv.first)) out.push_back(kv.first);
  return out;
}

bool KeyValueSource::parseAssignment(const std::string& assignment, std::map<std::string, std::string>* values) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) return false;
  (*values)[assignment.substr(0, eq)] = assignment.substr(eq + 1);
  return true;
}

}  // namespace bim_map_server
