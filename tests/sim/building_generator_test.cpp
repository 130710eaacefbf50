#include "travexplorer/sim/building_generator.hpp"

#include <gtest/gtest.h>

#include <map>
#include <set>

namespace travexplorer::sim {
namespace {

TEST(BuildingGenerator, DefaultConfigIsValidAndBadFieldsAreNamed) {
  EXPECT_FALSE(BuildingConfig{}.validate().has_value());
  BuildingConfig bad;
  bad.num_floors = 5;
  ASSERT_TRUE(bad.validate().has_value());
  EXPECT_EQ(bad.validate()->field, "BuildingConfig.num_floors");
  EXPECT_THROW((void)generate_building(bad, 1), ConfigError);
  BuildingConfig kinds;
  kinds.num_floors = 2;
  kinds.stair_kinds = {StairKind::kStraight, StairKind::kUShaped};
  ASSERT_TRUE(kinds.validate().has_value());
  EXPECT_EQ(kinds.validate()->field, "BuildingConfig.stair_kinds");
}

TEST(BuildingGenerator, SameSeedGivesSameTriangles) {
  const BuildingConfig cfg;
  for (uint64_t seed : {0ull, 7ull, 123456789ull}) {
    const Building a = generate_building(cfg, seed);
    const Building b = generate_building(cfg, seed);
    EXPECT_EQ(a.scene.hash(), b.scene.hash()) << "seed " << seed;
    EXPECT_EQ(a.scene.triangles().size(), b.scene.triangles().size());
  }
  EXPECT_NE(generate_building(cfg, 1).scene.hash(), generate_building(cfg, 2).scene.hash());
}

TEST(BuildingGenerator, FloorsAreThreeMetresApartAndFloorsAreLabelled) {
  std::set<int> floor_counts;
  for (uint64_t seed = 0; seed < 30; ++seed) {
    const Building b = generate_building(BuildingConfig{}, seed);
    ASSERT_GE(b.num_floors, 1);
    ASSERT_LE(b.num_floors, 3);
    floor_counts.insert(b.num_floors);
    EXPECT_EQ(int(b.stairs.size()), b.num_floors - 1);
    for (int f = 0; f < b.num_floors; ++f) {
      EXPECT_DOUBLE_EQ(b.floor_z(f), 3.0 * f);
      // Every room of floor f has a "floor" instance whose top is the walking surface.
      for (const Room& room : b.scene.rooms()) {
        if (room.floor != f) continue;
        bool found = false;
        for (const Instance& inst : b.scene.instances())
          if (inst.category == "floor" && inst.room_id == room.id) {
            found = true;
            EXPECT_NEAR(inst.bounds.max().z(), 3.0 * f, 1e-5);
          }
        EXPECT_TRUE(found) << "room " << room.id << " has no floor";
      }
    }
  }
  EXPECT_EQ(floor_counts, (std::set<int>{1, 2, 3}));
}

TEST(BuildingGenerator, FurnitureStandsInTheRoomsItBelongsTo) {
  const std::map<std::string, std::set<std::string>> allowed = {
      {"toilet", {"bathroom"}},          {"bed", {"bedroom"}},
      {"sofa", {"living_room"}},         {"tv_monitor", {"living_room", "bedroom", "office"}},
      {"sink", {"bathroom", "kitchen"}}, {"towel", {"bathroom"}},
      {"counter", {"kitchen"}},
  };
  std::map<std::string, int> count;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    const Building b = generate_building(BuildingConfig{}, seed);
    const Scene& s = b.scene;
    for (const Instance& inst : s.instances()) {
      ++count[inst.category];
      const auto it = allowed.find(inst.category);
      if (it != allowed.end()) {
        ASSERT_GE(inst.room_id, 0);
        EXPECT_TRUE(it->second.count(s.room(inst.room_id).type))
            << inst.category << " in " << s.room(inst.room_id).type << " (seed " << seed << ")";
      }
      static const std::set<std::string> structure = {"floor", "ceiling", "wall", "stairs"};
      if (!structure.count(inst.category)) {
        // Furniture lies inside its room and on its floor.
        ASSERT_GE(inst.room_id, 0) << inst.category;
        const Room& room = s.room(inst.room_id);
        EXPECT_EQ(inst.floor, room.floor);
        EXPECT_GE(inst.bounds.min().x(), room.bounds_xy.min().x() - 1e-6) << inst.category;
        EXPECT_LE(inst.bounds.max().x(), room.bounds_xy.max().x() + 1e-6) << inst.category;
        EXPECT_GE(inst.bounds.min().y(), room.bounds_xy.min().y() - 1e-6) << inst.category;
        EXPECT_LE(inst.bounds.max().y(), room.bounds_xy.max().y() + 1e-6) << inst.category;
        EXPECT_NEAR(inst.bounds.min().z(), room.floor_z_m, 1.5) << inst.category;
      }
    }
    // Chairs stand next to a table.
    for (int c : s.instances_of("chair")) {
      const Box3 cb = s.instance(c).bounds;
      bool near_table = false;
      for (int t : s.instances_of("table")) {
        const Box3 tb = s.instance(t).bounds;
        const double gx = std::max({0.0, tb.min().x() - cb.max().x(), cb.min().x() - tb.max().x()});
        const double gy = std::max({0.0, tb.min().y() - cb.max().y(), cb.min().y() - tb.max().y()});
        near_table = near_table || (gx < 0.1 && gy < 0.1);
      }
      EXPECT_TRUE(near_table) << "chair " << c << " seed " << seed;
    }
  }
  for (const char* cat : {"chair", "bed", "plant", "toilet", "tv_monitor", "sofa", "table", "cabinet", "rug", "picture",
                          "stool", "sink", "towel", "stairs"})
    EXPECT_GT(count[cat], 0) << cat << " never generated";
}

TEST(BuildingGenerator, StairsFollowTheBuildingCode) {
  std::set<StairKind> kinds;
  for (uint64_t seed = 0; seed < 40; ++seed) {
    const Building b = generate_building(BuildingConfig{}, seed);
    int open = 0;
    for (const StairInfo& st : b.stairs) {
      kinds.insert(st.kind);
      open += st.open;
      EXPECT_GE(st.riser_m, 0.15 - 1e-9);
      EXPECT_LE(st.riser_m, 0.19 + 1e-9);
      EXPECT_NEAR(st.riser_m * st.num_risers, 3.0, 1e-9);
      EXPECT_GE(st.tread_m, 0.25 - 1e-9);
      EXPECT_LE(st.tread_m, 0.30 + 1e-9);
      EXPECT_GE(st.width_m, 0.9 - 1e-9);
      EXPECT_LE(st.width_m, 1.3 + 1e-9);
      EXPECT_EQ(b.scene.instance(st.instance_id).category, "stairs");
      ASSERT_GE(st.path.size(), 2u);
      EXPECT_NEAR(st.path.front().z(), b.floor_z(st.lower_floor), 1e-9);
      EXPECT_NEAR(st.path.back().z(), b.floor_z(st.lower_floor + 1), 1e-9);
      // The stair's highest tread is one riser below the upper floor.
      EXPECT_NEAR(b.scene.instance(st.instance_id).bounds.max().z(), 3.0 * (st.lower_floor + 1) - st.riser_m, 1e-5);
    }
    if (!b.stairs.empty()) {
      EXPECT_GE(open, 1) << "seed " << seed;
    }
  }
  EXPECT_EQ(kinds.size(), 3u);
}

}  // namespace
}  // namespace travexplorer::sim
