#pragma once
// The one neighbour-list builder, asked for a list the way LAMMPS's neighbour requests are: the
// caller says which pairs (r_ij < factor (r_i + r_j) + reach + skin), half or full, and how
// finely to bin. The solver's Verlet list (neighbor_list.hpp) asks for a half list, the packing
// generator for full lists; both bin and walk the cells with CellList.
#include <cstdint>
#include <utility>
#include <vector>

#include "sinter/cell_list.hpp"

namespace sinter {

struct NeighborRequest {
  enum class List {
    half,  // each pair once, i < j, sorted by (i, j); positions anywhere (minimum image per pair)
    full   // each pair in the rows of both particles, with the periodic image fixed at build
           // (positions in [0, box)); a row's order: by neighbour cell, then index
  };
  List list = List::half;
  double factor = 1;     // pair (i, j) listed while r_ij < factor (r_i + r_j) + reach + skin
  double reach = 0;      // absolute extra range
  double skin = 0;
  int subdivisions = 1;  // full list: cells per cutoff length, skipping the cells out of a particle's range
                         // (the half list chooses its own from the radii)
  int threads = 1;       // the list does not depend on it
};

struct NeighborPairs {
  std::vector<std::pair<int, int>> pairs;  // half list
  std::vector<int> start, nbr;             // full list: row i is nbr[start[i] .. start[i + 1])
  std::vector<std::int8_t> shift;          // full list: 3 per entry, in box lengths (x_j + shift L - x_i)
};

// Builds the requested list of the n particles at xyz (interleaved) with radii r in a periodic
// box into `out` (only the members of its kind are written).
void build_neighbor_list(const NeighborRequest& request, const double* xyz, const double* r, int n, double box,
                         NeighborPairs& out);

// Updates a full list built by `request` after the particles `movers` (ascending) got new
// reference positions xyz (every position in [0, box)): their rows are searched anew, and in
// the other rows their old entries are dropped and the new ones appended (in mover order). The
// list then holds every pair closer than its cutoff at the reference positions, each particle's
// own; the rows of a refreshed list are no longer in cell order.
void refresh_full_rows(const NeighborRequest& request, const double* xyz, const double* r, int n, double box,
                       const std::vector<int>& movers, NeighborPairs& list);

}  // namespace sinter
