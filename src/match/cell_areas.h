// Geodesic cell areas and the validity of an embedding (thesis Sec. 3.7.3, Def. 3.1).
//
// The mesh is cut virtually along the embedded curves, never changed: every face the curves
// cross or touch is split into closed polygons by the curve segments inside it (a planar graph
// of the face's sides, the curve points on them, points inside the face and the segments, whose
// bounded faces are the polygons), in the face's intrinsic layout, so the polygons of a face
// tile it exactly. Polygons are then flood-filled across the pieces of mesh edges that are not
// cut; each region is assigned to the cell that has the curves bordering it on its left (cells
// list their edges counter-clockwise). Validity: no two curves cross or touch (other than at a
// complex vertex both end or pass at), no curve visits a point twice, every region borders
// curves of exactly one cell, every cell is exactly one region, and each cell cut open along its
// curves is a topological disc (connected, Euler characteristic 1). Errors name the edges or
// the cell. Areas are intrinsic (edge lengths), so the cell areas sum to the mesh area to
// round-off.
// Modelling code: heap allowed, no exceptions.
#pragma once

#include <cstdint>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "match/embedded_complex.h"

namespace ssm::match {

struct CellPolygon {
  uint32_t face = 0;  // mesh face it lies in
  int32_t cell = -1;  // complex cell it belongs to
  double area = 0.0;
  uint32_t corners = 0;  // number of polygon corners
};

struct CellAreas {
  std::vector<double> cell_area;      // A_c per complex cell
  double mesh_area = 0.0;             // sum of the (intrinsic) face areas
  std::vector<CellPolygon> polygons;  // pieces of faces crossed by curves
  std::vector<int32_t> face_cell;     // per face: its cell, or -1 if curves split it
  std::vector<int32_t> euler;         // per cell: Euler characteristic of the cut-open cell
  size_t split_faces = 0;             // faces split into more than one polygon
  size_t recut_faces = 0;  // faces the last computation cut (all, or the star's on an update)
};

// Cuts, flood-fills, checks validity (Def. 3.1) and measures the cells. kInvalidArgument with a
// message naming the edges or cell when the embedding is not valid.
Status compute_cell_areas(const EmbeddedComplex& embedded, CellAreas* out, Diagnostics& diag);

// The same after complex vertex `vertex` moved and its curves were recomputed
// (update_vertex_edges), all other curves unchanged: `areas` holds the result for the embedding
// before the move and is updated in place. Only the cells of the vertex's star change, and their
// union does not, so only the faces that union covers are cut and filled again (a fraction of
// the mesh when the complex has many cells). Equal to compute_cell_areas() to round-off (the
// polygons of one face may be listed in another order); whenever a moved curve leaves those
// faces or anything in them is not a valid embedding, it is compute_cell_areas() (same result,
// same error).
Status update_cell_areas(const EmbeddedComplex& embedded, uint32_t vertex, CellAreas* areas,
                         Diagnostics& diag);

// The same with the result in `after` and `before` unchanged (a line search's trial position:
// no copy of the areas first). On an error `after` is as compute_cell_areas() left it. With
// cells_only (F_h needs no more) a successful star update sets only after's cell_area, euler,
// mesh_area and recut_faces, skipping the O(mesh) merge of the polygon lists; the status and
// the cell areas are the same either way.
Status update_cell_areas(const EmbeddedComplex& embedded, uint32_t vertex, const CellAreas& before,
                         CellAreas* after, Diagnostics& diag, bool cells_only = false);

}  // namespace ssm::match
