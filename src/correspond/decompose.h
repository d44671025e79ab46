// Consistent decomposition of a mesh along geodesic cuts (thesis Sec. 2.6, Fig. 2.2-2.3): every
// edge of a cell complex (cell_complex.h) is realised on the mesh, the mesh is cut exactly along
// the curves, remeshed locally near them, and each cell's faces are checked to form a topological
// disc and returned as a patch with its corners.
//
// Steps of decompose():
//  1. Landmarks that are not mesh vertices are inserted (a face point splits its face in three,
//     an edge point splits its two faces), so every complex vertex is a mesh vertex; points within
//     snap_distance (relative to the local edge length) of a vertex snap to it.
//  2. Curves. A non-boundary edge is the shortest geodesic (geodesic/shortest_path.h) from a to b
//     through its via points in order, optionally in a curvature-weighted metric. A boundary edge
//     runs along the mesh boundary loop through a and b (both must be on the same loop). The loop
//     splits into two arcs between a and b; the edge takes the arc that contains its via points
//     (in order) and no other complex vertex; when both arcs qualify it takes the one that runs
//     from a to b in the boundary's own direction (the surface on the left of travel, i.e. along
//     the faces' boundary half-edges); when none does, kInvalidArgument names the edge.
//  3. Cut. Curve points on edges become vertices (points within snap_distance, or curve_snap
//     if larger, of a vertex snap to it); every face crossed is retriangulated so each curve
//     segment is a mesh edge; faces keep their orientation. Two curves sharing a point other than a
//     common end landmark, a curve passing through a complex vertex that is not its end or via
//     point, a curve visiting a point twice, or two curves crossing inside a face: kInvalidArgument
//     naming both edges.
//  4. Remeshing (options.remesh) near the cuts, never moving a cut vertex nor changing a cut
//     edge: edge flips that raise the smaller minimum angle of the two faces, allowed only when
//     the two diagonals pass within flip_deviation of each other (the surface hardly changes);
//     collapse of a non-cut vertex into a cut neighbour closer than collapse_fraction of the mean
//     edge length; tangential Laplacian smoothing of non-cut vertices near the cut, projected back
//     onto the original mesh, a move kept only if no face folds or loses min angle.
//  5. Patches: faces flood-filled between cut edges (and the mesh boundary); each component must
//     contain the cell's edges, be one topological disc (one boundary loop, Euler characteristic
//     1 after splitting the patch's vertices along cut edges with the same cell on both sides),
//     and its loop must meet the corners in the cell's order; otherwise an error naming the cell.
// Modelling code: heap allowed, no exceptions.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/diagnostics.h"
#include "core/status.h"
#include "correspond/cell_complex.h"
#include "geodesic/surface_point.h"
#include "mesh/triangle_mesh.h"

namespace ssm::correspond {

struct DecomposeOptions {
  // Curvature-weighted metric (0: Euclidean): edge lengths scaled per vertex by
  // 1 + curvature_weight * |K| * mean_edge_length^2 with K the angle-defect Gauss curvature,
  // so cuts prefer flat regions (Sec. 3.7's weighted metric in a simple form).
  double curvature_weight = 0.0;
  bool remesh = true;
  // Curve / landmark points closer to a vertex than snap_distance times the edge length snap to
  // it (no zero-area slivers).
  double snap_distance = 1e-4;
  // Geodesic curve points closer to a vertex than curve_snap times the edge length snap to it: the
  // curve then runs through that vertex instead of leaving a sliver next to it. Off by default:
  // it lengthens the curves (no longer geodesics; on the infant cap 0.05 made a midline 0.2 %
  // longer than the generator's plane border) and makes curves leaving one landmark touch at a
  // vertex next to it (seen on the icosphere octahedron). On the cap it raised the remeshed
  // minimum angle from ~0.2-0.4 to 1.2-2.3 degrees (instances 0-2).
  double curve_snap = 0.0;
  // Remeshing controls (see the header comment).
  int remesh_rounds = 4;
  // A flip is allowed when the old and new diagonals lie within flip_deviation (times the mean
  // edge length) of each other (0 for coplanar faces), so it changes the surface only by that.
  double flip_deviation = 1e-3;
  double collapse_fraction = 0.15;  // of the mean edge length
  double smoothing_step = 0.5;      // fraction of the Laplacian move
  int smoothing_ring = 2;           // smooth non-cut vertices within this many rings of a cut
  int steiner_points = -1;          // for the shortest-path strips (-1: the default)
};

struct Patch {
  std::vector<uint32_t> faces;          // faces of the cut mesh (Decomposition::mesh)
  TriangleMesh mesh;                    // the patch as its own mesh (vertices duplicated along a
                                        // self-touching edge)
  std::vector<uint32_t> to_cut_vertex;  // patch vertex -> cut-mesh vertex
  std::vector<uint32_t> loop;           // patch boundary loop (patch vertex ids), counter-
                                        // clockwise seen from the faces' front (interior on the
                                        // left), not repeating the first vertex
  std::vector<uint32_t> corners;        // index into loop of each corner, in the cell's edge order
                                        // (corner k = start of the cell's k-th edge)
  std::vector<double> edge_lengths;     // 3D length of each of the cell's boundary curves, in
                                        // cell order
  double area = 0.0;
};

struct DecomposeReport {
  double min_angle_before_deg = 0.0;  // smallest face angle of the cut mesh before remeshing
  double min_angle_after_deg = 0.0;   // after remeshing (== before when remesh is off)
  double min_angle_input_deg = 0.0;   // of the input mesh
  // Faces with an angle below 10 degrees: input, cut mesh before and after remeshing.
  size_t small_angle_faces_input = 0, small_angle_faces_before = 0, small_angle_faces_after = 0;
  size_t landmarks_inserted = 0;  // landmarks that were not vertices
  size_t points_snapped = 0;      // curve / landmark points snapped to a vertex
  size_t faces_split = 0;         // faces of the (landmark-refined) mesh retriangulated by cuts
  size_t vertices_added = 0;      // cut vertices added
  size_t flips = 0, collapses = 0, smoothed = 0;
  size_t dividing_edges_split = 0;  // interior edges joining two points of one curve, split
};

struct Decomposition {
  TriangleMesh mesh;                                 // the cut (and locally remeshed) mesh
  std::vector<uint32_t> landmark_vertex;             // per complex vertex: its vertex in `mesh`
  std::vector<std::vector<uint32_t>> edge_vertices;  // per complex edge: polyline of `mesh`
                                                     // vertices a -> b
  std::vector<double> edge_lengths;                  // per complex edge: 3D polyline length
  std::vector<int32_t> face_cell;                    // per face of `mesh`: its cell
  std::vector<uint8_t> cut_vertex;                   // per vertex of `mesh`: on a cut / complex
                                                     // vertex (1) or not (0)
  std::vector<Patch> patches;                        // per cell
  DecomposeReport report;
};

// landmarks: the surface point of each complex vertex on `mesh` (landmarks.size() ==
// complex.vertices.size()). The mesh must be a valid, consistently oriented, edge-manifold mesh.
Status decompose(const TriangleMesh& mesh, std::span<const geodesic::SurfacePoint> landmarks,
                 const CellComplex& complex, const DecomposeOptions& options, Decomposition* out,
                 Diagnostics& diag);

// Smallest interior angle (degrees) over the faces of a mesh (180 for an empty mesh).
double min_face_angle_deg(const TriangleMesh& mesh);

}  // namespace ssm::correspond
