#pragma once
/// PathSearch: the 3-D path search of Sec. V-B over the traversable support
/// voxels M_trav, with foothold-scale neighbourhoods, the step cost
/// J_step = r ||dk|| + lambda_esdf Phi(v_j) (Eq. J_step, Phi from Esdf), and a
/// multi-target Dijkstra that fills a whole row of J_geo in one run.
///
/// Graph: every traversable voxel is a node; v_i -> v_j is an edge when
/// (dx^2 + dy^2) r^2 <= foothold_radius^2, (dx, dy) != (0, 0) and
/// |dz| r <= max_climb, except that a long step (beyond the 8-neighbourhood)
/// is left out where two short steps through a common 8-neighbour make the
/// same move: long steps exist exactly at gaps, the graph keeps its
/// connectivity and stays as sparse as an 8-neighbourhood (open floor costs
/// the octile metric).
///
/// Node ids are stable between map changes: rebuild() numbers the nodes
/// densely in (x, y, z) order; update() keeps the ids of surviving nodes,
/// frees those of removed ones and reuses them (LIFO) for added ones, so after
/// an update ids are below node_id_bound() but not dense (test with
/// is_node()). Each node owns a chunk of a shared edge pool (capacity 8, 16,
/// 32, ... edges, a free list per size), so update() rewrites only the edge
/// lists of the nodes within one step of a change: O(change), not O(graph).
///
/// Costs are integers in millimetres: the length term is rounded UP
/// (ceil(1000 r ||dk||)), so any path costs at least the Euclidean length
/// between its end voxel centres (the TourPlanner's cache rule relies on
/// this); the safety term is round(1000 lambda_esdf Phi). Searches use a
/// circular bucket queue (Dial) and per-node arrays stamped with a search
/// generation, so a search allocates nothing in steady state.

#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "travexplorer/core/error.hpp"
#include "travexplorer/core/robot_body.hpp"
#include "travexplorer/core/types.hpp"
#include "travexplorer/core/voxel_grid.hpp"

namespace travexplorer {

class TraversabilityLayer;
struct TraversableUpdate;
class Esdf;
struct EsdfUpdate;

/// M_inf of Sec. V-A: the J_geo of an unreachable pair, in millimetres
/// (2^30 mm, about 1074 km). Finite costs are always below it; a tour of up to
/// 1000 nodes of M_inf arcs stays within the ATSP solver's 2^40 headroom.
inline constexpr uint32_t kInfiniteCostMm = uint32_t(1) << 30;

/// Settings of PathSearch (Sec. V-B). The paper gives no values; these are ours.
struct PathSearchConfig {
  /// Horizontal reach of one step: offsets with (dx^2 + dy^2) r^2 <= radius^2.
  /// 0.12 m at r = 0.05 reaches (2, 1): a one-voxel hole in a tread is stepped
  /// over, a two-voxel one is not. Keep it below the inflation radius (0.18 m)
  /// so a step never jumps over a wall: an obstacle between two traversable
  /// voxels would be within the radius of one of them and inflate it.
  double foothold_radius_m = RobotBody{}.foothold_radius_m;
  /// Largest |dz| of one step (the robot's max climb, INTERFACES.md).
  double max_climb_m = RobotBody{}.max_climb_m;
  /// lambda_esdf: safety weight (metres of path per unit Phi, per step).
  double lambda_esdf_m = 0.05;
  /// d_safe of Phi = max(0, (d_safe - d_obs) / d_safe).
  double d_safe_m = 0.30;
  /// snap(): how far (m) a query point may be from the nearest traversable voxel.
  double snap_radius_m = 0.30;
  /// Names the bad field, e.g. "PathSearch.foothold_radius_m: must be >= resolution ...".
  [[nodiscard]] Validation validate(double resolution_m) const;
};

/// Counters of the last search (for tests and benchmarks).
struct PathSearchStats {
  uint32_t settled = 0;        ///< nodes popped and settled
  uint32_t relaxed = 0;        ///< edge relaxations that improved a distance
  uint32_t targets_found = 0;  ///< distinct targets settled (including those the resumed tree had settled)
  bool resumed = false;        ///< the search grew the previous search's tree
};

/// When a multi-target search may stop before every target is settled
/// (PathSearch::search with a stop rule). settled() is called once per
/// distinct target node, in order of J_geo; done() is asked only when a cost
/// level is complete, so by then every target that costs the same as the last
/// one reported has been reported too. Targets not reported keep
/// kInfiniteCostMm.
class SearchStop {
 public:
  virtual ~SearchStop() = default;
  virtual void settled(int32_t node, uint32_t cost_mm) = 0;
  [[nodiscard]] virtual bool done() const = 0;
};

/// A recovered path: support voxels from the source to the target.
struct VoxelPath {
  std::vector<VoxelIndex> voxels;  ///< source first, target last
  uint32_t cost_mm = 0;            ///< J_geo of the path (sum of J_step), mm
};

/// Foothold graph over M_trav and its shortest-path searches. Not thread-safe.
/// Queries between map changes are const except search (reuses buffers).
class PathSearch {
 public:
  using Config = PathSearchConfig;

  /// Throws ConfigError when config.validate(resolution) fails.
  PathSearch(const Config& config, const GridGeometry& geometry);

  /// Rebuilds nodes (dense ids in (x, y, z) order), edges and safety
  /// penalties from M_trav (and the ESDF, if given: Phi of every node;
  /// without it Phi = 0). O(N log N); the reference for update().
  void rebuild(const TraversabilityLayer& trav, const Esdf* esdf = nullptr);
  /// The same from an explicit voxel set (duplicates allowed).
  void rebuild(std::span<const VoxelIndex> traversable, const Esdf* esdf = nullptr);
  /// Applies a change of M_trav in place: every voxel listed by `update`
  /// whose node status differs from trav.is_traversable() is added or
  /// removed, and only the edge lists of nodes within one foothold step of
  /// a changed voxel are recomputed (O(changed voxels), no allocation once
  /// the buffers have grown). Added nodes take Phi from the ESDF, if given
  /// (else 0); the Phi of surviving nodes changes only via update_costs().
  /// The graph then equals rebuild() of the same set (up to node ids).
  /// Returns true when the graph changed.
  bool update(const TraversabilityLayer& trav, const TraversableUpdate& update, const Esdf* esdf = nullptr);
  /// The same from explicit lists: `removed` voxels that are nodes are
  /// removed first, then `added` voxels that are not nodes are added.
  bool update(std::span<const VoxelIndex> added, std::span<const VoxelIndex> removed, const Esdf* esdf = nullptr);
  /// Refreshes Phi of the nodes the ESDF update changed. Returns true when a cost changed.
  bool update_costs(const Esdf& esdf, const EsdfUpdate& update);
  /// Sets Phi in [0, 1] of one node directly (callers with their own clearance, tests).
  void set_safety_penalty(int32_t node, double phi);

  /// Incremented by every change of nodes, edges or costs.
  [[nodiscard]] uint64_t version() const { return version_; }
  /// Bounding box (voxels) of every node added, removed or re-costed since
  /// version `since`, where added and removed nodes are grown by (1, 1,
  /// climb) so the box holds both ends of every edge that appeared, vanished
  /// or changed cost; `std::nullopt` when unknown (too old: treat as everything).
  [[nodiscard]] std::optional<IndexBox> changed_since(uint64_t since) const;

  /// Node id of a traversable voxel, or -1.
  [[nodiscard]] int32_t node_of(const VoxelIndex& v) const;
  /// The node nearest (Euclidean, voxel centres) to voxel v within
  /// snap_radius_m, or -1 (ties: the first in (dy, dx, z) scan order).
  [[nodiscard]] int32_t snap(const VoxelIndex& v) const;
  /// snap() of the support voxel under a standing point (the voxel containing
  /// p - (0, 0, 1e-3)).
  [[nodiscard]] int32_t snap_point(const Vec3& standing_point_world) const;
  /// Voxel of a live node (is_node(node)).
  [[nodiscard]] const VoxelIndex& voxel_of(int32_t node) const { return voxels_[size_t(node)]; }
  /// Number of live nodes.
  [[nodiscard]] size_t num_nodes() const { return live_nodes_; }
  /// Every node id is < node_id_bound(); equals num_nodes() right after rebuild().
  [[nodiscard]] size_t node_id_bound() const { return voxels_.size(); }
  /// True when `node` is the id of a live node.
  [[nodiscard]] bool is_node(int32_t node) const {
    return node >= 0 && size_t(node) < adj_.size() && adj_[size_t(node)].live;
  }
  /// Number of edges of all live nodes.
  [[nodiscard]] size_t num_edges() const { return live_edges_; }
  /// Edges of a live node n are [edge_begin(n), edge_end(n)), in (offset, z) order.
  [[nodiscard]] uint32_t edge_begin(int32_t node) const { return adj_[size_t(node)].begin; }
  [[nodiscard]] uint32_t edge_end(int32_t node) const { return adj_[size_t(node)].begin + adj_[size_t(node)].count; }
  [[nodiscard]] uint32_t edge_target(uint32_t e) const { return edges_[e].to; }
  /// J_step of edge e in mm: length term + the target's safety term.
  [[nodiscard]] uint32_t edge_cost_mm(uint32_t e) const { return edges_[e].len_mm + penalty_mm_[edges_[e].to]; }
  /// Safety term round(1000 lambda_esdf Phi) of a node, mm.
  [[nodiscard]] uint32_t penalty_mm(int32_t node) const { return penalty_mm_[size_t(node)]; }

  /// Multi-target Dijkstra from `source` (bucket queue): costs_mm[i] =
  /// J_geo(source, targets[i]) in mm, kInfiniteCostMm when unreachable or
  /// targets[i] is not a node (-1 or a freed id). `source`: -1 or a live node. Stops when every target is settled or
  /// the queue is empty; with no targets it settles every reachable node. The parents stay valid for path() until the
  /// next search or map change.
  ///
  /// A search from the source of the previous search, with no change of the
  /// graph in between, resumes that search's tree: it replays the nodes the
  /// tree has settled, in their settling order, and grows the tree only
  /// beyond them. The settling order of a bucket queue depends only on the
  /// source and the graph, so costs, parents, the stop rule's reports and
  /// the targets left unreported are those of a search from scratch; only
  /// last_stats().settled counts less (the nodes this call settled), and
  /// settled_cost() and path() also answer for nodes the tree settled earlier.
  const PathSearchStats& search(int32_t source, std::span<const int32_t> targets, std::span<uint32_t> costs_mm) {
    return search(source, targets, costs_mm, nullptr);
  }
  /// The same search, which also stops as soon as `stop` (when given) is done
  /// at a complete cost level. Settling order and parents are those of the
  /// plain search, so every reported cost is exact.
  const PathSearchStats& search(int32_t source, std::span<const int32_t> targets, std::span<uint32_t> costs_mm,
                                SearchStop* stop);
  /// Baseline: the same search with a std::priority_queue (lazy deletion).
  /// Same costs; used by the tests and bench_path. Invalidates path().
  const PathSearchStats& search_heap(int32_t source, std::span<const int32_t> targets, std::span<uint32_t> costs_mm);
  /// Forgets the last search: the next one starts from scratch (benchmarks of a cold search).
  void clear_search();
  /// Cost (mm) of `node` in the last search, kInfiniteCostMm if not settled.
  [[nodiscard]] uint32_t settled_cost(int32_t node) const;
  /// The path of the last search() to a settled node by parent backtracking;
  /// std::nullopt when the node was not settled.
  [[nodiscard]] std::optional<VoxelPath> path(int32_t target) const;
  /// The same into `out`, reusing its buffer; false (out cleared) when not settled.
  bool path(int32_t target, VoxelPath& out) const;
  /// Single pair: search + path. std::nullopt when unreachable or either is -1.
  [[nodiscard]] std::optional<VoxelPath> find_path(int32_t source, int32_t target);

  [[nodiscard]] const Config& config() const { return config_; }
  [[nodiscard]] const GridGeometry& geometry() const { return geometry_; }
  [[nodiscard]] const PathSearchStats& last_stats() const { return stats_; }

 private:
  struct Offset {
    int32_t dx, dy;
  };
  struct [[gnu::packed]] Edge {  // 6 bytes: more edges per cache line in the search
    uint32_t to;
    uint16_t len_mm;
  };
  struct Adjacency {
    uint32_t begin = 0;      // first slot of the node's chunk in edges_
    uint16_t count = 0;      // edges in use
    uint8_t size_class = 0;  // chunk capacity 8 << size_class
    bool live = false;
  };
  void build(std::vector<VoxelIndex>& voxels, const Esdf* esdf);
  /// Adds a node (not present) and links it into its column; returns its id.
  int32_t add_node(const VoxelIndex& v, uint32_t penalty_mm);
  /// Unlinks and frees a live node.
  void remove_node(int32_t node);
  /// Recomputes the edge list of a live node into its chunk (reallocated when too small).
  void compute_edges(int32_t node);
  /// The edge list of a live node into scratch_edges_.
  void gather_edges(int32_t node);
  /// Marks every live node whose edge list may depend on voxel v.
  void mark_dependents(const VoxelIndex& v);
  [[nodiscard]] uint32_t penalty_of(const VoxelIndex& v, const Esdf* esdf) const;
  uint32_t alloc_chunk(uint8_t size_class);
  // Columns: 8 x 8 tiles of column heads (the first node of a column; its
  // z-ascending list continues through next_in_column_), found through an
  // open-addressing table of tile keys (linear probing, backward-shift
  // deletion). A node's whole step window lies in at most four tiles.
  static constexpr int32_t kTileBits = 3;
  static constexpr int32_t kTileMask = (1 << kTileBits) - 1;
  struct Tile {
    int32_t heads[1 << (2 * kTileBits)];
    uint32_t columns;
  };
  [[nodiscard]] int32_t tile_of(int32_t tx, int32_t ty) const;
  [[nodiscard]] int32_t column_head(int32_t x, int32_t y) const {
    const int32_t t = tile_of(x >> kTileBits, y >> kTileBits);
    return t < 0 ? -1 : tiles_[size_t(t)].heads[size_t(((y & kTileMask) << kTileBits) | (x & kTileMask))];
  }
  int32_t* column_head_ref(int32_t x, int32_t y);
  void column_insert(int32_t x, int32_t y, int32_t head);
  void column_erase(int32_t x, int32_t y);
  /// window_heads_[o] = column_head(x + offsets_[o].dx, y + offsets_[o].dy).
  void gather_window(int32_t x, int32_t y);
  void record_change(const IndexBox& box);
  /// Recomputes the edge lists of the dirty nodes and logs `box` (changed voxels) grown to both ends of their edges.
  bool finish_update(const IndexBox& box);
  /// Starts a search generation from `source` (-1: none), with no tree to resume.
  void begin_search(int32_t source);
  /// begin_search and a bucket-queue tree holding only the source (resumable).
  void begin_tree(int32_t source);
  /// Stamps the targets of one search call; returns how many distinct valid ones there are.
  uint32_t stamp_targets(std::span<const int32_t> targets);
  void push_entry(uint32_t bucket, uint32_t node);
  /// Settles nodes of the tree until `remaining` targets are settled (unless
  /// all_nodes), the stop rule is done at a complete level (report_limit set
  /// to it) or the queue is empty.
  void grow(uint32_t remaining, bool all_nodes, SearchStop* stop, bool ask_stop, uint32_t& report_limit);

  Config config_;
  GridGeometry geometry_;
  int32_t climb_voxels_ = 4;
  int32_t reach_voxels_ = 2;             // R: |dx|, |dy| <= R for every offset
  std::vector<Offset> offsets_;          // horizontal offsets of one step
  std::vector<uint32_t> via_begin_;      // per offset: range of via_ (long offsets only)
  std::vector<uint32_t> via_;            // offset indices of the common 8-neighbours of (0, 0) and a long offset
  std::vector<uint32_t> offset_len_mm_;  // [offset * (2 climb + 1) + dz + climb]
  // Nodes by id (free ids: adj_[id].live == false).
  std::vector<VoxelIndex> voxels_;
  std::vector<int32_t> next_in_column_;
  std::vector<Adjacency> adj_;
  std::vector<uint32_t> penalty_mm_;
  std::vector<int32_t> free_ids_;
  size_t live_nodes_ = 0;
  size_t live_edges_ = 0;
  // Edge pool and its free chunks per size class.
  std::vector<Edge> edges_;
  std::vector<std::vector<uint32_t>> free_chunks_;
  std::vector<Edge> scratch_edges_;
  std::vector<int32_t> window_heads_;  // per offset: column head around the node being computed
  // Column tiles.
  std::vector<Tile> tiles_;
  std::vector<int32_t> free_tiles_;
  std::vector<uint64_t> tile_keys_;
  std::vector<int32_t> tile_ids_;  // -1: empty slot
  uint64_t tile_mask_ = 0;
  size_t num_tiles_ = 0;
  std::vector<int32_t> window_tiles_;
  // update() scratch.
  std::vector<uint32_t> dirty_stamp_;
  uint32_t dirty_generation_ = 0;
  std::vector<int32_t> dirty_;
  // Change log for changed_since().
  uint64_t version_ = 0;
  struct Change {
    uint64_t version;
    IndexBox box;
  };
  std::vector<Change> changes_;
  uint64_t oldest_logged_ = 0;  // changed_since(v) is known for v >= this
  // Per-search state, stamped with the search generation.
  uint32_t generation_ = 0;
  struct NodeState {
    uint32_t stamp = 0;  // 2 gen: reached, 2 gen + 1: settled
    uint32_t dist = 0;
    uint32_t parent = 0;
    uint32_t penalty = 0;  // mirror of penalty_mm_ (one cache line per relaxation)
  };
  std::vector<NodeState> state_;
  std::vector<uint32_t> target_stamp_;  // == target_generation_: a target of the current call
  uint32_t target_generation_ = 0;
  // The growing tree of the current source: the queue's state between calls.
  struct Tree {
    uint32_t level = 0;  // cost level being settled (the bucket d)
    size_t queued = 0;   // entries in the bucket lists
    uint32_t free_entry = UINT32_MAX;
    uint32_t used = 0;       // entries of queue_ ever used by this tree
    bool complete = false;   // every reachable node settled
    bool resumable = false;  // a search from source_ may grow this tree
  };
  Tree tree_;
  std::vector<uint32_t> settle_log_;  // nodes in settling order
  struct QueueEntry {
    uint32_t node;
    uint32_t next;
  };
  std::vector<uint32_t> bucket_head_;  // circular bucket array: first entry of each LIFO list
  std::vector<QueueEntry> queue_;      // entry pool of the bucket lists
  uint32_t bucket_mask_ = 0;
  std::vector<std::pair<uint32_t, uint32_t>> heap_;
  int32_t source_ = -1;
  bool parents_valid_ = false;
  PathSearchStats stats_;
};

}  // namespace travexplorer
