// Tests of wm/reference.hpp (docs/reference.md): the alignment recovers a known similarity and
// the detail-line resampling rebuilds REF exactly from a re-indexed copy; a marked blob is read
// after simplification + similarity + 20 % crop; an unmarked copy through the same attacks is
// not read with the true key against a MARKED reference (and the closest-point alternative,
// which copies REF's mark, is); random keys stay inside the binomial band at P_f = 1e-2; the
// result is the same for 1 and 2 threads; bad input is refused with the file named.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "wm/attack.hpp"
#include "wm/document.hpp"
#include "wm/error.hpp"
#include "wm/reference.hpp"
#include "wm/threads.hpp"
#include "wm/watermark.hpp"

namespace {

const char* kKey = "reference test key";

wm::Stream stream_of_file(const std::string& path) {
  wm::Stream s;
  s.source = wm::read_document_file(path);
  s.positions = s.source.mesh.positions;
  return s;
}

wm::Mesh mesh_of(const std::string& path) { return wm::read_document_file(path).mesh; }

// The files every detection test shares, made once: the blob marked with kKey, and the marked
// and the unmarked blob through simplification to 50 % of the edges, a random similarity and a
// 20 % crop (the tools, as a user would run them).
struct Files {
  std::string dir, original, marked, marked_attacked, unmarked_attacked;
  int level = -1;
};

const Files& files() {
  static const Files f = [] {
    Files r;
    r.dir = wmtest::temp_dir();
    r.original = wmtest::source_dir() + "/data/blob.obj";
    r.marked = r.dir + "/marked.obj";
    auto e =
        wmtest::run(wmtest::tool("wm-embed") + " -q --key '" + kKey + "' '" + r.original + "' -o '" + r.marked + "'");
    REQUIRE(e.status == 0);
    const std::string chain = " chain 'simplify --ratio 0.5' 'similarity --seed 5' 'crop --fraction 0.2' ";
    r.marked_attacked = r.dir + "/marked_attacked.obj";
    r.unmarked_attacked = r.dir + "/unmarked_attacked.obj";
    REQUIRE(
        wmtest::run(wmtest::tool("wm-attack") + chain + "'" + r.marked + "' -o '" + r.marked_attacked + "'").status ==
        0);
    REQUIRE(wmtest::run(wmtest::tool("wm-attack") + chain + "'" + r.original + "' -o '" + r.unmarked_attacked + "'")
                .status == 0);
    wm::Stream m = stream_of_file(r.marked);
    r.level = wm::StreamDetector(m, {}).detect(kKey).level;
    REQUIRE(r.level >= 0);
    return r;
  }();
  return f;
}

wm::Verdict detect_against(const wm::Reference& ref, const std::string& suspect, const std::string& key,
                           wm::DetectStreamOptions o = {}, wm::ReferenceResult* out = nullptr) {
  const wm::ReferenceResult r = ref.resample(mesh_of(suspect), suspect);
  if (out) *out = r;
  o.normalize = false;
  return wm::StreamDetector(ref.resampled_stream(r, suspect), ref.hierarchy(), o).detect(key);
}

}  // namespace

TEST_CASE("reference: a re-indexed similar copy is aligned and resampled back onto REF exactly") {
  const std::string path = wmtest::source_dir() + "/data/blob.obj";
  wm::ReferenceOptions o;
  o.mode = wm::ResampleMode::detail_line;
  const wm::Reference ref(stream_of_file(path), o);
  wm::Mesh suspect = mesh_of(path);
  wm::SimilarityOptions so;
  so.seed = 11;
  const wm::SimilarityTransform t = wm::similarity(suspect, so);
  wmtest::Rng rng(3);
  suspect = wmtest::shuffled(suspect, rng);
  const wm::ReferenceResult r = ref.resample(suspect, "copy");
  const wm::Mesh m = mesh_of(path);
  const double diag = wm::bbox_diagonal(m);
  // The alignment undoes the similarity: its scale is 1/s.
  CHECK(r.alignment.scale * t.scale == doctest::Approx(1.0).epsilon(1e-9));
  CHECK(r.alignment.residual < 1e-9);
  CHECK(r.resampling.vertices == m.num_vertices());
  CHECK(r.resampling.unresolved == 0);
  double worst = 0;
  for (std::size_t i = 0; i < m.positions.size(); ++i)
    worst = std::max(worst, std::fabs(r.positions[i] - m.positions[i]));
  CHECK(worst < 1e-9 * diag);
}

TEST_CASE("reference: the blob through simplification 50 %, a random similarity and a 20 % crop") {
  // One test case, so that the files are made once (each test case runs in its own process).
  SUBCASE("the marked blob is read after simplification 50 %, a similarity and a 20 % crop") {
    const Files& f = files();
    // Blind, the copy is not semi-regular any more: nothing to read.
    CHECK_THROWS_AS(wm::StreamDetector(stream_of_file(f.marked_attacked), {}), wm::InputError);
    for (const std::string& ref_path : {f.marked, f.original}) {
      CAPTURE(ref_path);
      const wm::Reference ref(stream_of_file(ref_path));
      wm::ReferenceResult r;
      const wm::Verdict v = detect_against(ref, f.marked_attacked, kKey, {}, &r);
      CHECK(v.detected);
      CHECK(v.level == f.level);
      CHECK(v.result.z > 6.5);  // 7.7 to 7.9 measured; the threshold of 6 levels at 1e-8 is 5.9
      // The crop leaves part of REF without surface; it is counted, not guessed.
      CHECK(r.resampling.share() > 0.5);
      CHECK(r.resampling.share() < 0.95);
      CHECK(r.resampling.unresolved == r.resampling.vertices - r.resampling.resolved);
      CHECK(r.alignment.residual < 1e-3);
    }
  }
  SUBCASE("a marked REF lends its mark to an unmarked copy only with the closest-point resampling") {
    const Files& f = files();
    const wm::Stream marked = stream_of_file(f.marked);
    wm::DetectStreamOptions one;
    one.level = f.level;
    one.detect.p_false = 1e-2;
    const wm::Verdict normal = detect_against(wm::Reference(marked), f.unmarked_attacked, kKey, one);
    CHECK_FALSE(normal.detected);
    CHECK(std::fabs(normal.result.z) < 3.0);
    wm::ReferenceOptions closest;
    closest.mode = wm::ResampleMode::closest;
    const wm::Verdict copied = detect_against(wm::Reference(marked, closest), f.unmarked_attacked, kKey, one);
    CHECK(copied.detected);
    CHECK(copied.result.z > 10.0);
  }
  SUBCASE("REF's hierarchy given to the detector: the same verdicts as recovering it from the resampled mesh") {
    const Files& f = files();
    const wm::Reference ref(stream_of_file(f.marked));
    for (const std::string& suspect : {f.marked_attacked, f.unmarked_attacked}) {
      CAPTURE(suspect);
      const wm::Stream s = ref.resampled_stream(ref.resample(mesh_of(suspect), suspect), suspect);
      wm::DetectStreamOptions o;
      o.normalize = false;
      const wm::StreamDetector known(s, ref.hierarchy(), o), recovered(s, o);
      CHECK(known.depth() == recovered.depth());
      CHECK(known.levels() == recovered.levels());
      CHECK(known.tests() == recovered.tests());
      for (const std::string& key : {std::string(kKey), wm::random_key(5, 0), wm::random_key(5, 1)}) {
        const wm::Verdict a = known.detect(key), b = recovered.detect(key);
        CHECK(a.level == b.level);
        CHECK(a.result.z == b.result.z);  // bit for bit
        CHECK(a.result.threshold == b.result.threshold);
        CHECK(a.detected == b.detected);
      }
    }
    // A hierarchy of another mesh is refused.
    wm::Stream other;
    other.source.mesh = wmtest::icosahedron();
    other.positions = other.source.mesh.positions;
    CHECK_THROWS_AS(wm::StreamDetector(other, ref.hierarchy(), {}), std::invalid_argument);
  }
  SUBCASE("2,000 random keys on an unmarked copy: false alarms inside the binomial band at P_f = 1e-2") {
    const Files& f = files();
    const wm::Reference ref(stream_of_file(f.marked));
    const wm::ReferenceResult r = ref.resample(mesh_of(f.unmarked_attacked), "unmarked");
    wm::DetectStreamOptions o;
    o.normalize = false;
    o.level = f.level;
    o.detect.p_false = 1e-2;
    const wm::StreamDetector det(ref.resampled_stream(r, "unmarked"), ref.hierarchy(), o);
    REQUIRE(det.tests() == 1);
    std::size_t over = 0;
    const std::size_t keys = 2000;
    for (std::size_t k = 0; k < keys; ++k) over += det.detect(wm::random_key(17, k)).detected;
    // Binomial(2000, 0.01): mean 20, σ = 4.45; ±3.3σ.
    CAPTURE(over);
    CHECK(over >= 6);
    CHECK(over <= 34);
  }
  SUBCASE("results are bit-identical for 1 and 2 threads") {
    const Files& f = files();
    const wm::Stream marked = stream_of_file(f.marked);
    const wm::Mesh suspect = mesh_of(f.marked_attacked);
    std::vector<double> one, two;
    {
      wm::ThreadLimit limit(1);
      one = wm::Reference(marked).resample(suspect, "s").positions;
    }
    {
      wm::ThreadLimit limit(2);
      two = wm::Reference(marked).resample(suspect, "s").positions;
    }
    CHECK(one == two);
  }
  SUBCASE("bad input is refused, naming the file") {
    // Not semi-regular: the simplified copy as a reference.
    const Files& f = files();
    try {
      wm::Reference bad(stream_of_file(f.marked_attacked));
      FAIL("a non semi-regular reference was accepted");
    } catch (const wm::InputError& e) {
      CHECK(e.file() == f.marked_attacked);
      CHECK(std::string(e.what()).find("not semi-regular") != std::string::npos);
    }
    const wm::Reference ref(stream_of_file(f.marked));
    wm::Mesh flat;
    flat.positions = {0, 0, 0, 1, 0, 0, 2, 0, 0};
    flat.faces = {0, 1, 2};
    CHECK_THROWS_AS(ref.resample(flat, "flat.obj"), wm::InputError);
    wm::ReferenceOptions o;
    o.trim = 0;
    CHECK_THROWS_AS(wm::validate(o), wm::UsageError);
    o = {};
    o.detail_bound = -1;
    CHECK_THROWS_AS(wm::validate(o), wm::UsageError);
  }
  SUBCASE("wm-detect --reference, one file or a folder matched by the wm-embed report") {
    const Files& f = files();
    const std::string det = wmtest::tool("wm-detect") + " -q --key '" + std::string(kKey) + "' ";
    auto one = wmtest::run(det + "--json --reference '" + f.marked + "' '" + f.marked_attacked + "'");
    CHECK(one.status == 0);
    for (const char* field :
         {"\"detected\":true", "\"icp_iterations\":", "\"icp_residual\":", "\"resampled\":", "\"unresolved\":"})
      CHECK(one.out.find(field) != std::string::npos);
    // A folder of references and the report that made them.
    const std::string refs = f.dir + "/refs", found = f.dir + "/found";
    REQUIRE(wmtest::run("mkdir -p '" + refs + "' '" + found + "' && cp '" + f.original + "' '" + f.dir + "/blob.obj'")
                .status == 0);
    auto e = wmtest::run(wmtest::tool("wm-embed") + " -q --json --key '" + kKey + "' '" + f.dir +
                         "/blob.obj' --out-dir '" + refs + "'");
    REQUIRE(e.status == 0);
    wmtest::write_text(f.dir + "/report.jsonl", e.out);
    REQUIRE(wmtest::run("cp '" + f.marked_attacked + "' '" + found + "/blob-copy.obj'").status == 0);
    auto bulk = wmtest::run(det + "--reference '" + refs + "' --embed-report '" + f.dir + "/report.jsonl' '" + found +
                            "/blob-copy.obj'");
    CHECK(bulk.status == 0);
    CHECK(bulk.out.rfind("present", 0) == 0);
    // No reference matches this name: an input error naming the suspect.
    REQUIRE(wmtest::run("cp '" + f.marked_attacked + "' '" + found + "/other.obj'").status == 0);
    auto none = wmtest::run(det + "--reference '" + refs + "' '" + found + "/other.obj'");
    CHECK(none.status == 3);
    CHECK(none.err.find("other.obj") != std::string::npos);
  }
}
