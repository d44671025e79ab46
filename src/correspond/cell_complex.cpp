#include "correspond/cell_complex.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>

#include "core/file_io.h"
#include "core/result.h"

namespace ssm::correspond {

int32_t CellComplex::vertex_index(std::string_view name) const {
  for (size_t i = 0; i < vertices.size(); ++i) {
    if (vertices[i] == name) return static_cast<int32_t>(i);
  }
  return -1;
}

namespace {

// A minimal JSON tree: enough for the complex format (no \u escapes).
struct Member;

struct Node {
  enum Type { kNull, kBool, kNumber, kString, kArray, kObject } type = kNull;
  bool flag = false;
  double number = 0;
  std::string text;
  std::vector<Member> members;  // object
  std::vector<Node> elements;   // array
  size_t offset = 0;            // byte offset of the value in the text

  const Node* get(const char* key) const;
};

// An object member. Not a std::pair: clang with libstdc++ 12 refuses a pair of an incomplete
// Node (it checks the pair's traits while Node is being defined).
struct Member {
  std::string first;
  Node second;
};

const Node* Node::get(const char* key) const {
  for (const auto& m : members) {
    if (m.first == key) return &m.second;
  }
  return nullptr;
}

class Reader {
 public:
  Reader(std::string_view text, Diagnostics& diag) : s_(text), diag_(diag) {}

  Status document(Node* root) {
    SSM_TRY(parse(root, 0));
    blank();
    if (pos_ != s_.size()) return bad("unexpected characters after the document");
    return Status::kOk;
  }

 private:
  Status bad(const char* what) {
    return diag_.fail(Status::kMalformed, "cell complex JSON: %s at byte %zu", what, pos_);
  }
  void blank() {
    while (pos_ < s_.size() &&
           (s_[pos_] == ' ' || s_[pos_] == '\n' || s_[pos_] == '\r' || s_[pos_] == '\t')) {
      ++pos_;
    }
  }
  bool take(char c) {
    blank();
    if (pos_ < s_.size() && s_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  Status parse(Node* n, int depth) {
    if (depth > 24) return bad("nested too deeply");
    blank();
    n->offset = pos_;
    if (pos_ >= s_.size()) return bad("document ends where a value was expected");
    const char c = s_[pos_];
    if (c == '{') {
      ++pos_;
      n->type = Node::kObject;
      if (take('}')) return Status::kOk;
      do {
        blank();
        if (pos_ >= s_.size() || s_[pos_] != '"') return bad("expected a quoted key");
        std::string key;
        SSM_TRY(quoted(&key));
        if (!take(':')) return bad("expected ':' after a key");
        n->members.push_back(Member{std::move(key), Node{}});
        SSM_TRY(parse(&n->members.back().second, depth + 1));
      } while (take(','));
      if (!take('}')) return bad("expected ',' or '}' in an object");
      return Status::kOk;
    }
    if (c == '[') {
      ++pos_;
      n->type = Node::kArray;
      if (take(']')) return Status::kOk;
      do {
        n->elements.emplace_back();
        SSM_TRY(parse(&n->elements.back(), depth + 1));
      } while (take(','));
      if (!take(']')) return bad("expected ',' or ']' in an array");
      return Status::kOk;
    }
    if (c == '"') {
      n->type = Node::kString;
      return quoted(&n->text);
    }
    static const char* const kWords[] = {"true", "false", "null"};
    for (const char* w : kWords) {
      const size_t len = std::strlen(w);
      if (s_.substr(pos_, len) == w) {
        pos_ += len;
        n->type = w[0] == 'n' ? Node::kNull : Node::kBool;
        n->flag = w[0] == 't';
        return Status::kOk;
      }
    }
    // Number: copy the candidate characters so strtod never reads past the view.
    size_t end = pos_;
    while (end < s_.size() && std::strchr("+-0123456789.eE", s_[end]) != nullptr) ++end;
    if (end == pos_ || end - pos_ > 64) return bad("expected a value");
    char buffer[72];
    std::memcpy(buffer, s_.data() + pos_, end - pos_);
    buffer[end - pos_] = '\0';
    char* stop = nullptr;
    const double v = std::strtod(buffer, &stop);
    if (stop != buffer + (end - pos_) || !std::isfinite(v)) return bad("malformed number");
    n->type = Node::kNumber;
    n->number = v;
    pos_ = end;
    return Status::kOk;
  }
  Status quoted(std::string* out) {
    ++pos_;
    while (pos_ < s_.size() && s_[pos_] != '"') {
      char c = s_[pos_++];
      if (c == '\\') {
        if (pos_ >= s_.size()) break;
        const char e = s_[pos_++];
        if (e == 'u') return bad("\\u escapes are not supported");
        c = e == 'n' ? '\n' : e == 't' ? '\t' : e == 'r' ? '\r' : e;
      }
      out->push_back(c);
    }
    if (pos_ >= s_.size()) return bad("unterminated string");
    ++pos_;
    return Status::kOk;
  }

  std::string_view s_;
  Diagnostics& diag_;
  size_t pos_ = 0;
};

Status field_error(Diagnostics& diag, const Node& n, const char* what) {
  return diag.fail(Status::kMalformed, "cell complex JSON: %s (value at byte %zu)", what, n.offset);
}

Status vertex_by_name(const CellComplex& k, const Node& n, const char* role, size_t edge,
                      uint32_t* out, Diagnostics& diag) {
  if (n.type != Node::kString) {
    return diag.fail(Status::kMalformed,
                     "cell complex JSON: edge %zu: '%s' must be a vertex name (byte %zu)", edge + 1,
                     role, n.offset);
  }
  const int32_t i = k.vertex_index(n.text);
  if (i < 0) {
    return diag.fail(Status::kMalformed,
                     "cell complex JSON: edge %zu: '%s' names unknown vertex '%s' (byte %zu)",
                     edge + 1, role, n.text.c_str(), n.offset);
  }
  *out = static_cast<uint32_t>(i);
  return Status::kOk;
}

std::string edge_label(const CellComplex& k, size_t e) {
  const ComplexEdge& edge = k.edges[e];
  std::string s = "edge " + std::to_string(e + 1);
  if (!edge.name.empty()) s += " '" + edge.name + "'";
  return s;
}

void append_quoted(std::string* out, const std::string& s) {
  out->push_back('"');
  for (char c : s) {
    if (c == '"' || c == '\\') out->push_back('\\');
    out->push_back(c);
  }
  out->push_back('"');
}

}  // namespace

Status parse_complex_json(std::string_view text, CellComplex* out, Diagnostics& diag) {
  if (out == nullptr) return diag.fail(Status::kNullArgument, "parse_complex_json: out is null");
  *out = CellComplex{};
  Node root;
  SSM_TRY(Reader(text, diag).document(&root));
  if (root.type != Node::kObject) return field_error(diag, root, "the document must be an object");
  const Node* format = root.get("format");
  if (format == nullptr || format->type != Node::kString || format->text != "ssmkit-cell-complex") {
    return field_error(diag, format ? *format : root, "'format' must be \"ssmkit-cell-complex\"");
  }
  if (const Node* version = root.get("format_version")) {
    if (version->type != Node::kNumber || version->number != 1.0) {
      return diag.fail(Status::kVersionMismatch,
                       "cell complex JSON: format_version must be 1 (byte %zu)", version->offset);
    }
  }
  const Node* vertices = root.get("vertices");
  if (vertices == nullptr || vertices->type != Node::kArray) {
    return field_error(diag, vertices ? *vertices : root, "'vertices' must be an array of names");
  }
  for (const Node& v : vertices->elements) {
    if (v.type != Node::kString) return field_error(diag, v, "a vertex must be a name string");
    out->vertices.push_back(v.text);
  }
  const Node* edges = root.get("edges");
  if (edges == nullptr || edges->type != Node::kArray) {
    return field_error(diag, edges ? *edges : root, "'edges' must be an array");
  }
  for (size_t i = 0; i < edges->elements.size(); ++i) {
    const Node& e = edges->elements[i];
    if (e.type != Node::kObject) return field_error(diag, e, "an edge must be an object");
    ComplexEdge edge;
    const Node* from = e.get("from");
    const Node* to = e.get("to");
    if (from == nullptr || to == nullptr) {
      return diag.fail(Status::kMalformed,
                       "cell complex JSON: edge %zu needs 'from' and 'to' (byte %zu)", i + 1,
                       e.offset);
    }
    SSM_TRY(vertex_by_name(*out, *from, "from", i, &edge.a, diag));
    SSM_TRY(vertex_by_name(*out, *to, "to", i, &edge.b, diag));
    if (const Node* name = e.get("name")) {
      if (name->type != Node::kString)
        return field_error(diag, *name, "an edge 'name' must be a string");
      edge.name = name->text;
    }
    if (const Node* boundary = e.get("boundary")) {
      if (boundary->type != Node::kBool)
        return field_error(diag, *boundary, "'boundary' must be true or false");
      edge.boundary = boundary->flag;
    }
    if (const Node* via = e.get("via")) {
      if (via->type != Node::kArray)
        return field_error(diag, *via, "'via' must be an array of vertex names");
      for (const Node& p : via->elements) {
        uint32_t index = 0;
        SSM_TRY(vertex_by_name(*out, p, "via", i, &index, diag));
        edge.via.push_back(index);
      }
    }
    out->edges.push_back(std::move(edge));
  }
  const Node* cells = root.get("cells");
  if (cells == nullptr || cells->type != Node::kArray) {
    return field_error(diag, cells ? *cells : root, "'cells' must be an array");
  }
  for (const Node& c : cells->elements) {
    if (c.type != Node::kObject) return field_error(diag, c, "a cell must be an object");
    ComplexCell cell;
    const Node* name = c.get("name");
    if (name == nullptr || name->type != Node::kString)
      return field_error(diag, c, "a cell needs a 'name' string");
    cell.name = name->text;
    const Node* list = c.get("edges");
    if (list == nullptr || list->type != Node::kArray) {
      return diag.fail(Status::kMalformed,
                       "cell complex JSON: cell '%s' needs an 'edges' array (byte %zu)",
                       cell.name.c_str(), c.offset);
    }
    for (const Node& id : list->elements) {
      // Either a signed 1-based id or an edge name with an optional leading '-'.
      if (id.type == Node::kNumber) {
        if (id.number != std::floor(id.number) || std::fabs(id.number) > 1e9) {
          return field_error(diag, id, "an edge id must be an integer");
        }
        cell.edges.push_back(static_cast<int32_t>(id.number));
      } else if (id.type == Node::kString) {
        const bool reversed = !id.text.empty() && id.text[0] == '-';
        const std::string key =
            reversed || (!id.text.empty() && id.text[0] == '+') ? id.text.substr(1) : id.text;
        int32_t found = 0;
        for (size_t e = 0; e < out->edges.size(); ++e) {
          if (!key.empty() && out->edges[e].name == key) found = static_cast<int32_t>(e + 1);
        }
        if (found == 0) {
          return diag.fail(Status::kMalformed,
                           "cell complex JSON: cell '%s' names unknown edge '%s' (byte %zu)",
                           cell.name.c_str(), id.text.c_str(), id.offset);
        }
        cell.edges.push_back(reversed ? -found : found);
      } else {
        return field_error(diag, id, "a cell edge must be a signed id or an edge name");
      }
    }
    out->cells.push_back(std::move(cell));
  }
  return validate_complex(*out, diag);
}

Status read_complex_json(const char* path, CellComplex* out, Diagnostics& diag) {
  if (path == nullptr) return diag.fail(Status::kNullArgument, "read_complex_json: path is null");
  std::string bytes;
  SSM_TRY(read_whole_file(path, &bytes, diag));
  const Status s = parse_complex_json(bytes, out, diag);
  if (s != Status::kOk) return diag.add_context("%s: ", path);
  return Status::kOk;
}

Status validate_complex(const CellComplex& k, Diagnostics& diag) {
  if (k.vertices.empty() || k.edges.empty() || k.cells.empty()) {
    return diag.fail(Status::kInvalidArgument,
                     "cell complex: needs vertices, edges and cells (%zu, %zu, %zu)",
                     k.vertices.size(), k.edges.size(), k.cells.size());
  }
  std::map<std::string, size_t> seen;
  for (size_t i = 0; i < k.vertices.size(); ++i) {
    if (k.vertices[i].empty())
      return diag.fail(Status::kInvalidArgument, "cell complex: vertex %zu has no name", i);
    if (!seen.emplace(k.vertices[i], i).second) {
      return diag.fail(Status::kInvalidArgument, "cell complex: vertex name '%s' is listed twice",
                       k.vertices[i].c_str());
    }
  }
  seen.clear();
  for (const ComplexCell& c : k.cells) {
    if (c.name.empty())
      return diag.fail(Status::kInvalidArgument, "cell complex: a cell has no name");
    if (!seen.emplace(c.name, 0).second) {
      return diag.fail(Status::kInvalidArgument, "cell complex: cell name '%s' is used twice",
                       c.name.c_str());
    }
  }
  const size_t nv = k.vertices.size();
  for (size_t e = 0; e < k.edges.size(); ++e) {
    const ComplexEdge& edge = k.edges[e];
    const std::string label = edge_label(k, e);
    if (edge.a >= nv || edge.b >= nv) {
      return diag.fail(Status::kInvalidArgument, "cell complex: %s: end vertex out of range",
                       label.c_str());
    }
    if (edge.a == edge.b && (edge.via.empty() || edge.boundary)) {
      return diag.fail(Status::kInvalidArgument,
                       "cell complex: %s: a loop (from == to) needs via points and "
                       "cannot be a boundary edge",
                       label.c_str());
    }
    for (uint32_t v : edge.via) {
      if (v >= nv)
        return diag.fail(Status::kInvalidArgument, "cell complex: %s: via point out of range",
                         label.c_str());
      if (v == edge.a || v == edge.b) {
        return diag.fail(Status::kInvalidArgument,
                         "cell complex: %s: via point '%s' is an end of the edge", label.c_str(),
                         k.vertices[v].c_str());
      }
    }
  }
  std::vector<int> forward(k.edges.size(), 0), backward(k.edges.size(), 0);
  for (const ComplexCell& c : k.cells) {
    if (c.edges.empty())
      return diag.fail(Status::kInvalidArgument, "cell '%s': no edges", c.name.c_str());
    for (int32_t id : c.edges) {
      if (id == 0 ||
          static_cast<size_t>(id > 0 ? id : -static_cast<int64_t>(id)) > k.edges.size()) {
        return diag.fail(Status::kInvalidArgument,
                         "cell '%s': edge id %d out of range (1..%zu, signed)", c.name.c_str(), id,
                         k.edges.size());
      }
      (id > 0 ? forward : backward)[static_cast<size_t>(id > 0 ? id : -id) - 1]++;
    }
    for (size_t i = 0; i < c.edges.size(); ++i) {
      const int32_t id = c.edges[i];
      const int32_t nx = c.edges[(i + 1) % c.edges.size()];
      if (signed_edge_end(k, id) != signed_edge_start(k, nx)) {
        return diag.fail(
            Status::kInvalidArgument,
            "cell '%s': the cycle does not close: edge %d ends at '%s' but edge %d starts at '%s'",
            c.name.c_str(), id, k.vertices[signed_edge_end(k, id)].c_str(), nx,
            k.vertices[signed_edge_start(k, nx)].c_str());
      }
    }
  }
  for (size_t e = 0; e < k.edges.size(); ++e) {
    const std::string label = edge_label(k, e);
    const int uses = forward[e] + backward[e];
    if (uses == 0)
      return diag.fail(Status::kInvalidArgument, "cell complex: %s is used by no cell",
                       label.c_str());
    if (uses > 2) {
      return diag.fail(Status::kInvalidArgument,
                       "cell complex: %s is used %d times (at most twice)", label.c_str(), uses);
    }
    if (forward[e] == 2 || backward[e] == 2) {
      return diag.fail(
          Status::kInvalidArgument,
          "cell complex: %s is used twice the same way round (two cells must traverse a shared "
          "edge in opposite directions)",
          label.c_str());
    }
    if (k.edges[e].boundary && uses != 1) {
      return diag.fail(Status::kInvalidArgument,
                       "cell complex: boundary %s is used %d times (exactly once)", label.c_str(),
                       uses);
    }
  }
  return Status::kOk;
}

std::string complex_json(const CellComplex& k) {
  std::string out =
      "{\n  \"format\": \"ssmkit-cell-complex\",\n  \"format_version\": 1,\n  \"vertices\": [";
  for (size_t i = 0; i < k.vertices.size(); ++i) {
    if (i) out += ", ";
    append_quoted(&out, k.vertices[i]);
  }
  out += "],\n  \"edges\": [\n";
  for (size_t e = 0; e < k.edges.size(); ++e) {
    const ComplexEdge& edge = k.edges[e];
    out += "    {";
    if (!edge.name.empty()) {
      out += "\"name\": ";
      append_quoted(&out, edge.name);
      out += ", ";
    }
    out += "\"from\": ";
    append_quoted(&out, k.vertices[edge.a]);
    out += ", \"to\": ";
    append_quoted(&out, k.vertices[edge.b]);
    if (edge.boundary) out += ", \"boundary\": true";
    if (!edge.via.empty()) {
      out += ", \"via\": [";
      for (size_t i = 0; i < edge.via.size(); ++i) {
        if (i) out += ", ";
        append_quoted(&out, k.vertices[edge.via[i]]);
      }
      out += "]";
    }
    out += e + 1 < k.edges.size() ? "},\n" : "}\n";
  }
  out += "  ],\n  \"cells\": [\n";
  for (size_t c = 0; c < k.cells.size(); ++c) {
    out += "    {\"name\": ";
    append_quoted(&out, k.cells[c].name);
    out += ", \"edges\": [";
    for (size_t i = 0; i < k.cells[c].edges.size(); ++i) {
      if (i) out += ", ";
      out += std::to_string(k.cells[c].edges[i]);
    }
    out += c + 1 < k.cells.size() ? "]},\n" : "]}\n";
  }
  out += "  ]\n}\n";
  return out;
}

}  // namespace ssm::correspond
