#include "runtime/json.hpp"

#include <cmath>

#include "runtime/atomic_file.hpp"
#include "runtime/errors.hpp"

namespace grainlab {

std::string json_text(const Json& value) {
  // nlohmann prints non-finite numbers as null; `replace` turns bytes that are not UTF-8 into U+FFFD instead of
  // throwing, so an exception message with a stray byte still gets recorded.
  return value.dump(2, ' ', false, Json::error_handler_t::replace) + "\n";
}

void write_json_file(const std::string& path, const Json& value) { write_file_atomically(path, json_text(value)); }

Json parse_json(const std::string& text, const std::string& name) {
  try {
    return Json::parse(text);
  } catch (const Json::parse_error& e) {
    // "[json.exception.parse_error.101] parse error at line 3, column 1: syntax error ..." -> from "line" on
    std::string what = e.what();
    const auto at = what.find("line ");
    if (at != std::string::npos) what = what.substr(at);
    throw InputError(name + ": not valid JSON: " + what);
  }
}

Json read_json_object(const std::string& path) {
  Json j = parse_json(read_whole_file(path, "the JSON file"), path);
  if (!j.is_object())
    throw InputError(path + ": the top level is a JSON " + std::string(j.type_name()) + ", not an object");
  return j;
}

std::string string_member(const Json& object, const std::string& key) {
  const auto it = object.find(key);
  return it != object.end() && it->is_string() ? it->get<std::string>() : std::string();
}

namespace {
void flatten_into(const Json& v, const std::string& name, std::vector<std::pair<std::string, double>>& out) {
  const auto child = [&](const std::string& key) { return name.empty() ? key : name + "." + key; };
  if (v.is_object()) {
    for (const auto& [key, member] : v.items()) flatten_into(member, child(key), out);
  } else if (v.is_array()) {
    for (std::size_t k = 0; k < v.size(); ++k) flatten_into(v[k], child(std::to_string(k)), out);
  } else if (v.is_boolean()) {
    out.emplace_back(name, v.get<bool>() ? 1.0 : 0.0);
  } else if (v.is_number()) {
    const double x = v.get<double>();
    if (std::isfinite(x)) out.emplace_back(name, x);  // as the file has it: a non-finite number is written null
  }
}
}  // namespace

std::vector<std::pair<std::string, double>> flatten_numbers(const Json& value) {
  std::vector<std::pair<std::string, double>> out;
  flatten_into(value, "", out);
  return out;
}

}  // namespace grainlab
