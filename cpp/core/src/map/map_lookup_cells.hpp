// The per-cell claims of ReachabilityLookup (internal to hwall_core; the rule is written out
// in hwall/map/map_lookup.hpp, step 5, and its safety argument in docs/map_format.md,
// "The lookup between nodes").
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "hwall/map/map_data.hpp"
#include "hwall/map/map_lookup.hpp"

namespace hwall::map::detail {

// Appends the claims of cell (i, j, k) (d nodes j, j1; z nodes k, k1) under `rule`, in
// increasing s, disjoint at every point of the cell.
void appendCellPieces(const MapData& map, std::size_t i, std::int32_t j, std::int32_t j1,
                      std::int32_t k, std::int32_t k1, LookupRule rule,
                      std::vector<CellPiece>& out);

}  // namespace hwall::map::detail
