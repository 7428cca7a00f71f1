// One description per serialised type (runtime/fields.hpp): the field lists keep the byte layouts checkpoints were
// written with, decoding refuses other versions naming both, and the equality names the field that differs.
#include "tests/test_support.hpp"

#include <string>

#include "runtime/checkpoint.hpp"
#include "runtime/errors.hpp"
#include "runtime/fields.hpp"

using namespace grainlab;

TEST_CASE("fields: a servo state and a material pair keep their checkpoint byte layouts", "[fields][checkpoint]") {
  ServoState s;
  s.target_stress = 1e5;
  s.relaxation = 0.4;
  s.max_speed = 0.01;
  s.gain_interval = 3;
  s.gain = 2.5e-9;
  s.cycles_since_gain = 2;
  s.updates = 17;
  s.measured = true;
  s.stress = 9.9e4;
  s.wall_stress[0] = 9.8e4;
  s.wall_stress[1] = 1.0e5;
  s.area = 4e-6;
  s.normal_stiffness = 3e6;
  s.contacts = 41;
  s.outward_speed = -1e-4;
  BlobWriter layout;  // the layout of version 1, field by field as it was first written
  layout.put(std::uint32_t{1}).put(s.target_stress).put(s.relaxation).put(s.max_speed).put(s.gain_interval).put(s.gain);
  layout.put(s.cycles_since_gain).put(s.updates).put_bool(s.measured).put(s.stress);
  layout.put(s.wall_stress[0]).put(s.wall_stress[1]).put(s.area).put(s.normal_stiffness).put(s.contacts);
  layout.put(s.outward_speed);
  CHECK(encode_servo_state(s) == layout.bytes());
  CHECK(first_difference(decode_servo_state(layout.bytes()), s).empty());

  MaterialPair m;
  m.kn = 1e5;
  m.ks = 2e4;
  m.friction = 0.42;
  m.rolling_friction = 0.36;
  m.dashpot_mode = 1;
  BlobWriter pair;
  for (double v :
       {m.kn, m.ks, m.emod, m.kratio, m.friction, m.rolling_friction, m.normal_damping_ratio, m.shear_damping_ratio})
    pair.put(v);
  pair.put(static_cast<std::int32_t>(m.dashpot_mode));
  BlobWriter w;
  write_value(w, m);
  CHECK(w.bytes() == pair.bytes());
}

TEST_CASE("fields: decoding refuses another version naming both, and short or long bytes", "[fields][checkpoint]") {
  ServoState s;
  std::string bytes = encode(s);
  std::string other = bytes;
  other[0] = 7;  // version 7 (native byte order: the low byte first on every machine grainlab builds for)
  CHECK_THROWS_WITH(decode<ServoState>(other, "run/checkpoint.bin servo"),
                    Catch::Contains("run/checkpoint.bin servo") && Catch::Contains("format version 7") &&
                        Catch::Contains("reads version 1"));
  CHECK_THROWS_WITH(decode<ServoState>(bytes.substr(0, bytes.size() - 3), "servo"), Catch::Contains("truncated"));
  CHECK_THROWS_WITH(decode<ServoState>(bytes + "x", "servo"), Catch::Contains("bytes after the last field"));
}

TEST_CASE("fields: the equality names the first field that differs", "[fields]") {
  MaterialTable a;
  a.ball_ball = {MaterialPair{}, MaterialPair{}};
  a.ball_wall = {MaterialPair{}};
  MaterialTable b = a;
  CHECK(first_difference(a, b).empty());
  b.ball_ball[1].rolling_friction = 0.1;
  CHECK(first_difference(a, b) == "ball_ball[1].rolling_friction");
  b = a;
  b.ball_wall.clear();
  CHECK(first_difference(a, b) == "ball_wall");
  b = a;
  b.wall_materials = 2;
  CHECK(first_difference(a, b) == "wall_materials");
}

TEST_CASE("fields: simulation settings keep the checkpoint's SETT layout and, flags as int, the box fingerprint's",
          "[fields][checkpoint]") {
  SimulationSettings st;
  st.timestep = 2.5e-7;
  st.auto_timestep = true;
  st.safety_factor = 0.7;
  st.timestep_interval = 50;
  st.density_scaling = false;
  st.local_damping = 0.3;
  st.gravity = {0.0, -1.5, -9.81};
  st.skin = 1e-4;
  st.reorder_interval = 4;
  st.max_step_displacement = 2e-6;
  st.damping_predictor = true;
  // Both layouts as they were written field by field, flags as one byte and as a 4-byte int.
  BlobWriter byte_flags, int_flags;
  for (BlobWriter* w : {&byte_flags, &int_flags}) {
    const auto flag = [&](bool b) {
      if (w == &byte_flags)
        w->put_bool(b);
      else
        w->put(static_cast<int>(b));
    };
    w->put(st.timestep);
    flag(st.auto_timestep);
    w->put(st.safety_factor).put(st.timestep_interval);
    flag(st.density_scaling);
    w->put(st.local_damping).put(st.gravity.x).put(st.gravity.y).put(st.gravity.z).put(st.skin);
    w->put(st.reorder_interval).put(st.max_step_displacement);
    flag(st.damping_predictor);
  }
  BlobWriter a, b;
  write_value(a, st);
  write_value<BoolAs::int32>(b, st);
  CHECK(a.bytes() == byte_flags.bytes());
  CHECK(b.bytes() == int_flags.bytes());
  CHECK(a.bytes().size() + 3 * (sizeof(int) - 1) == b.bytes().size());
  BlobReader r(a.bytes(), "settings");
  SimulationSettings back;
  read_value(r, back);
  CHECK(r.done());
  CHECK(first_difference(back, st).empty());
  back.damping_predictor = false;
  CHECK(first_difference(back, st) == "damping_predictor");
}
