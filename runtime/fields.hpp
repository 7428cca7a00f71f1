#pragma once
/// @file fields.hpp
/// @brief One description per serialised type. A specialisation `Fields<T>` lists the fields of T once, in their
/// one order:
///
///     template <> struct Fields<MaterialPair> {
///       template <class V, class... X> static void visit(V&& v, X&... x) { v("kn", x.kn...); v("ks", x.ks...); }
///     };
///
/// and everything that walks a T walks that list: `write_fields`/`encode` (checkpoint records, the bytes of input
/// fingerprints), `read_fields`/`decode`, and `first_difference` (the equality that refuses a changed run, naming
/// the field). A field added to the list is added to all of them. `static constexpr std::uint32_t version` in a
/// specialisation makes `encode` start with it and `decode` refuse another, naming both versions.
///
/// Encoding of a field (native byte order, as the checkpoint file): arithmetic types as their bytes, bool as one
/// byte 0/1, std::string as a u64 size then the bytes, Vec3 as three doubles, std::vector as a u64 count then its
/// elements, C arrays and std::pair element by element, described types by their fields; `stored_as<S>(x)` keeps x
/// as the arithmetic type S (a layout that stored a flag as int), `nested(x)` as its own blob (u64 size, then
/// `encode(x)`). `write_value<BoolAs::int32>` keeps every bool as a 4-byte int instead: the layout input
/// fingerprints have had from the start, so that a fingerprint stays the same when its fields become a list.
#include <array>
#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "runtime/checkpoint.hpp"
#include "runtime/errors.hpp"

namespace grainlab {

template <class T>
struct Fields;

/// A field kept in the stream as the arithmetic type S.
template <class S, class T>
struct StoredAs {
  T& value;
};
template <class S, class T>
StoredAs<S, T> stored_as(T& v) {
  return {v};
}

/// A field kept as its own blob (u64 size, then encode(value): version first when its type has one).
template <class T>
struct Nested {
  T& value;
};
template <class T>
Nested<T> nested(T& v) {
  return {v};
}

namespace fields_detail {

template <class T, class = void>
struct described : std::false_type {};
template <class T>
struct described<T, std::void_t<decltype(sizeof(Fields<T>))>> : std::true_type {};

template <class T, class = void>
struct versioned : std::false_type {};
template <class T>
struct versioned<T, std::void_t<decltype(Fields<T>::version)>> : std::true_type {};

template <class T>
struct is_vector : std::false_type {};
template <class T, class A>
struct is_vector<std::vector<T, A>> : std::true_type {};
template <class T>
struct is_std_array : std::false_type {};
template <class T, std::size_t N>
struct is_std_array<std::array<T, N>> : std::true_type {};
template <class T>
struct is_pair : std::false_type {};
template <class A, class B>
struct is_pair<std::pair<A, B>> : std::true_type {};

}  // namespace fields_detail

/// How write_value keeps a bool: one byte 0/1 (checkpoints), or a 4-byte int 0/1 (input fingerprints).
enum class BoolAs { byte, int32 };

template <BoolAs B = BoolAs::byte, class T>
void write_fields(BlobWriter& w, const T& x);
template <class T>
void read_fields(BlobReader& r, T& x);
template <class T>
std::string encode(const T& x);
template <class T>
T decode(std::string_view bytes, const std::string& what);

template <BoolAs B = BoolAs::byte, class T>
void write_value(BlobWriter& w, const T& x) {
  using namespace fields_detail;
  if constexpr (std::is_same<T, bool>::value && B == BoolAs::int32) {
    w.put(static_cast<std::int32_t>(x));
  } else if constexpr (std::is_arithmetic<T>::value) {
    w.put(x);
  } else if constexpr (std::is_same<T, std::string>::value) {
    w.put_string(x);
  } else if constexpr (std::is_same<T, Vec3>::value) {
    w.put(x);
  } else if constexpr (std::is_array<T>::value || is_std_array<T>::value) {
    for (const auto& e : x) write_value<B>(w, e);
  } else if constexpr (is_vector<T>::value) {
    using E = typename T::value_type;
    if constexpr (std::is_arithmetic<E>::value && !std::is_same<E, bool>::value) {
      w.put_vector(x);  // the same bytes as element by element, in one copy
    } else {
      w.put(static_cast<std::uint64_t>(x.size()));
      for (const auto& e : x) write_value<B>(w, e);
    }
  } else if constexpr (is_pair<T>::value) {
    write_value<B>(w, x.first);
    write_value<B>(w, x.second);
  } else {
    static_assert(described<T>::value, "write_value: a type without Fields<T>");
    write_fields<B>(w, x);
  }
}
template <BoolAs B = BoolAs::byte, class S, class T>
void write_value(BlobWriter& w, const StoredAs<S, T>& s) {
  w.put(static_cast<S>(s.value));
}
template <BoolAs B = BoolAs::byte, class T>
void write_value(BlobWriter& w, const Nested<T>& n) {
  w.put_string(encode(n.value));
}

template <class T>
void read_value(BlobReader& r, T& x) {
  using namespace fields_detail;
  if constexpr (std::is_same<T, bool>::value) {
    x = r.get_bool();
  } else if constexpr (std::is_arithmetic<T>::value) {
    x = r.get<T>();
  } else if constexpr (std::is_same<T, std::string>::value) {
    x = r.get_string();
  } else if constexpr (std::is_same<T, Vec3>::value) {
    x = r.get_vec3();
  } else if constexpr (std::is_array<T>::value || is_std_array<T>::value) {
    for (auto& e : x) read_value(r, e);
  } else if constexpr (is_vector<T>::value) {
    using E = typename T::value_type;
    if constexpr (std::is_arithmetic<E>::value && !std::is_same<E, bool>::value) {
      r.get_vector(x);
    } else {
      x.resize(r.get_count(1));
      for (auto& e : x) read_value(r, e);
    }
  } else if constexpr (is_pair<T>::value) {
    read_value(r, x.first);
    read_value(r, x.second);
  } else {
    static_assert(described<T>::value, "read_value: a type without Fields<T>");
    read_fields(r, x);
  }
}
template <class S, class T>
void read_value(BlobReader& r, StoredAs<S, T> s) {
  if constexpr (std::is_same<T, bool>::value)
    s.value = r.get<S>() != 0;
  else
    s.value = static_cast<T>(r.get<S>());
}
template <class T>
void read_value(BlobReader& r, Nested<T> n) {
  n.value = decode<T>(r.get_string(), "nested record");
}

/// "" when a and b hold the same values, else the (dotted) name of the first field that differs.
template <class T>
std::string first_difference(const T& a, const T& b);

template <class T>
std::string value_difference(const T& a, const T& b) {
  using namespace fields_detail;
  if constexpr (std::is_arithmetic<T>::value || std::is_same<T, std::string>::value) {
    return a == b ? "" : "=";
  } else if constexpr (std::is_same<T, Vec3>::value) {
    return a.x == b.x && a.y == b.y && a.z == b.z ? "" : "=";
  } else if constexpr (std::is_array<T>::value || is_std_array<T>::value || is_vector<T>::value) {
    if (std::size(a) != std::size(b)) return "=";
    for (std::size_t k = 0; k < std::size(a); ++k) {
      const std::string d = value_difference(a[k], b[k]);
      if (!d.empty()) return "[" + std::to_string(k) + "]" + (d == "=" ? "" : d);
    }
    return "";
  } else if constexpr (is_pair<T>::value) {
    return value_difference(a.first, b.first).empty() && value_difference(a.second, b.second).empty() ? "" : "=";
  } else {
    const std::string d = first_difference(a, b);
    return d.empty() ? "" : "." + d;
  }
}
template <class S, class T>
std::string value_difference(const StoredAs<S, T>& a, const StoredAs<S, T>& b) {
  return value_difference(a.value, b.value);
}
template <class T>
std::string value_difference(const Nested<T>& a, const Nested<T>& b) {
  return value_difference(a.value, b.value);
}

template <BoolAs B, class T>
void write_fields(BlobWriter& w, const T& x) {
  Fields<T>::visit([&w](const char*, const auto& f) { write_value<B>(w, f); }, x);
}

template <class T>
void read_fields(BlobReader& r, T& x) {
  Fields<T>::visit([&r](const char*, auto&& f) { read_value(r, f); }, x);
}

template <class T>
std::string first_difference(const T& a, const T& b) {
  std::string first;
  Fields<T>::visit(
      [&first](const char* name, const auto& fa, const auto& fb) {
        if (!first.empty()) return;
        const std::string d = value_difference(fa, fb);
        if (!d.empty()) first = d == "=" ? std::string(name) : name + d;
      },
      a, b);
  return first;
}

/// Refuse a record of another layout version, naming both (InputError starting with `what`).
inline void check_format_version(std::uint32_t found, std::uint32_t expected, const std::string& what) {
  if (found != expected)
    throw InputError(what + ": format version " + std::to_string(found) + "; this grainlab reads version " +
                     std::to_string(expected) + " (written by another grainlab: rerun in a fresh output directory)");
}

/// x as a blob, its type's version first when it has one.
template <class T>
std::string encode(const T& x) {
  BlobWriter w;
  if constexpr (fields_detail::versioned<T>::value) w.put(Fields<T>::version);
  write_value(w, x);
  return w.bytes();
}

/// A list as a blob with the caller's layout version first.
template <class T>
std::string encode_list(std::uint32_t version, const std::vector<T>& list) {
  BlobWriter w;
  w.put(version);
  write_value(w, list);
  return w.bytes();
}

/// What encode wrote. Throws InputError starting with `what` when the bytes are short, too long, or of another
/// version (naming both).
template <class T>
T decode(std::string_view bytes, const std::string& what) {
  BlobReader r(bytes, what);
  if constexpr (fields_detail::versioned<T>::value) {
    check_format_version(r.get<std::uint32_t>(), Fields<T>::version, what);
  }
  T x{};
  read_value(r, x);
  if (!r.done()) r.fail("bytes after the last field");
  return x;
}

/// What encode_list wrote (InputError starting with `what` for another version, naming both).
template <class T>
std::vector<T> decode_list(std::string_view bytes, std::uint32_t version, const std::string& what) {
  BlobReader r(bytes, what);
  check_format_version(r.get<std::uint32_t>(), version, what);
  std::vector<T> list;
  read_value(r, list);
  if (!r.done()) r.fail("bytes after the last field");
  return list;
}

// ---- the runtime's described types

/// In the order of the checkpoint's SETT section and of the box job's inputs fingerprint (flags as int there).
template <>
struct Fields<SimulationSettings> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("timestep", x.timestep...);
    v("auto_timestep", x.auto_timestep...);
    v("safety_factor", x.safety_factor...);
    v("timestep_interval", x.timestep_interval...);
    v("density_scaling", x.density_scaling...);
    v("local_damping", x.local_damping...);
    v("gravity", x.gravity...);
    v("skin", x.skin...);
    v("reorder_interval", x.reorder_interval...);
    v("max_step_displacement", x.max_step_displacement...);
    v("damping_predictor", x.damping_predictor...);
  }
};

template <>
struct Fields<MaterialPair> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("kn", x.kn...);
    v("ks", x.ks...);
    v("emod", x.emod...);
    v("kratio", x.kratio...);
    v("friction", x.friction...);
    v("rolling_friction", x.rolling_friction...);
    v("normal_damping_ratio", x.normal_damping_ratio...);
    v("shear_damping_ratio", x.shear_damping_ratio...);
    v("dashpot_mode", stored_as<std::int32_t>(x.dashpot_mode)...);
  }
};

template <>
struct Fields<MaterialTable> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("ball_materials", x.ball_materials...);
    v("wall_materials", x.wall_materials...);
    v("ball_ball", x.ball_ball...);
    v("ball_wall", x.ball_wall...);
  }
};

template <>
struct Fields<WallLoad> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("force", x.force...);
    v("moment", x.moment...);
    v("contacts", x.contacts...);
    v("normal_stiffness", x.normal_stiffness...);
    v("radial_force", x.radial_force...);
  }
};

template <>
struct Fields<ServoSettings> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("relaxation", x.relaxation...);
    v("max_speed", x.max_speed...);
    v("gain_interval", x.gain_interval...);
  }
};

template <>
struct Fields<ServoState> {
  static constexpr std::uint32_t version = 1;
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("target_stress", x.target_stress...);
    v("relaxation", x.relaxation...);
    v("max_speed", x.max_speed...);
    v("gain_interval", x.gain_interval...);
    v("gain", x.gain...);
    v("cycles_since_gain", x.cycles_since_gain...);
    v("updates", x.updates...);
    v("measured", x.measured...);
    v("stress", x.stress...);
    v("wall_stress", x.wall_stress...);
    v("area", x.area...);
    v("normal_stiffness", x.normal_stiffness...);
    v("contacts", x.contacts...);
    v("outward_speed", x.outward_speed...);
  }
};

}  // namespace grainlab
