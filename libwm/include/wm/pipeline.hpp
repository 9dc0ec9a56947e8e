// wm/pipeline.hpp — the recipes every program runs: a document as a stream, the pose step, and
// the whole embedding of one document (paper §4: §4.2 pose, §4.1 analysis, §4.3 marking).
//
// The tools, the benchmark and the tests call these instead of chaining the steps of
// normalize.hpp and watermark.hpp by hand, so that the recipe exists once:
//
//   Stream s = stream_of_document(read_document_file(path));   // positions as in the file
//   DocumentMark m = mark_document(s, key, options);           // pose, hierarchy, mark
//   Output o = write_document(s.source, m.positions);          // only positions changed
//
// A stream that already carries a pose (after normalization) or a hierarchy (after analysis)
// keeps them: each step runs only when its result is missing, which is what lets the staged
// chain (normalize, then analyze, then embed) and the one-command embedding give the same bytes.
#pragma once

#include <string_view>
#include <vector>

#include "wm/document.hpp"
#include "wm/normalize.hpp"
#include "wm/watermark.hpp"
#include "wm/wmc.hpp"

namespace wm {

// A stream at its first stage: the document and its own welded positions (no pose, no
// hierarchy, no mark).
Stream stream_of_document(Document document);

// The pose step (paper §4.2): when the stream has no pose yet, computes the pose of its current
// geometry and replaces its positions by the normalized ones; a stream with a pose is left as
// it is. Throws InputError (naming the source) for a mesh without faces, whose pose is not
// defined, and for a component of zero area.
void normalize_stream(Stream& stream, const NormalizeOptions& options = {});

// The outcome of mark_document.
struct DocumentMark {
  MarkReport report;
  // The marked geometry in the source's own frame: what write_document receives.
  std::vector<double> positions;
};

// The embedding recipe on one stream: the pose step when the stream has no pose; when it has no
// hierarchy, the analysis (strict recovery, falling back to relaxed recovery so that components
// that are not semi-regular pass through unchanged, listed in the report); then the marking of
// the chosen level (watermark.hpp mark_stream). The stream is left holding the marked stage
// (hierarchy, coefficients, mark record, marked normalized positions), ready for write_wmc.
// Throws InputError when a stream with a hierarchy has no pose (it was analysed in the file's
// own coordinates, which the detector would not reproduce), and when no coefficient at all
// could be marked.
DocumentMark mark_document(Stream& stream, std::string_view key, const MarkOptions& options);

}  // namespace wm
