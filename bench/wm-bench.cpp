// wm-bench: throughput figures (faces per second) for the hot paths. It prints; it asserts
// nothing (speed targets live here, never in a timed unit test).
//
//   wm-bench [--quick] [--threads N] [--remesh-input FILE] [SECTION...]
//            sections: io multires watermark attacks bulk remesh reference (default: all)
//
// The test mesh is semi-regular: an icosahedron split 3 times (1280 faces, the "base of about
// 1000 faces"), displaced deterministically, then split 5 more times and displaced again, so
// 1,310,720 faces whose wavelet coefficients are all non-zero (data/blob.obj is the same shape
// with 3 fine splits). --quick uses 3 fine splits (82k faces).
//
// bulk: a library of 51 small GLBs (the same shape, stretched differently per file, with 1, 2 or
// 3 fine splits: 5,120, 20,480 or 81,920 faces) written to a temporary folder and marked by the
// wm-embed program beside wm-bench (`wm-embed --out-dir`, the code path of docs/bulk.md), with
// --threads 1 and --threads 2. --quick: 1 or 2 fine splits.
//
// remesh: wm::remesh_rewrite at J = 5 (default size: about the input's faces) of an irregular
// mesh: the test mesh with 3 fine splits (82k faces) whose every third interior edge is flipped,
// or FILE (--remesh-input, e.g. igea.ply); seconds per 100,000 input faces, time per phase and
// the process's peak resident memory.
// reference (docs/reference.md): the test mesh, marked, is the reference; the suspect is it
// after a random similarity, its vertices and faces in random order (another index order, so
// nothing can be matched by index). Times: preparing REF (hierarchy, coefficients, pose,
// closest-point structure), then per suspect alignment + resampling, and detection on the
// resampled mesh (StreamDetector set-up + one key).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <map>
#include <sys/resource.h>
#include <unistd.h>
#include <vector>

#include "wm/attack.hpp"
#include "wm/document.hpp"
#include "wm/watermark.hpp"
#include "wm/hierarchy.hpp"
#include "wm/pipeline.hpp"
#include "wm/remesh.hpp"
#include "wm/reference.hpp"
#include "wm/subdivide.hpp"
#include "wm/threads.hpp"
#include "wm/wavelet.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Runs f `reps` times and returns the best time (the least disturbed run).
template <class F>
double best_of(int reps, F&& f) {
  double best = 1e300;
  for (int i = 0; i < reps; ++i) {
    auto t0 = Clock::now();
    f();
    best = std::min(best, seconds_since(t0));
  }
  return best;
}

// The displacements of scripts/make_sample.py: an asymmetric coarse shape (distinct PCA axes,
// non-zero skewness, so one frame), then fine bumps that give every level detail.
void coarse_shape(wm::Mesh& m) {
  for (std::size_t v = 0; v < m.num_vertices(); ++v) {
    double* p = &m.positions[3 * v];
    double r = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    double x = p[0] / r, y = p[1] / r, z = p[2] / r;
    double s = 1 + 0.3 * x + 0.35 * x * x * x + 0.25 * y * y * y + 0.2 * z * z * z + 0.1 * x * y + 0.15 * y * z;
    p[0] = 1.6 * s * x;
    p[1] = 1.1 * s * y;
    p[2] = 0.8 * s * z;
  }
}

void bumps(wm::Mesh& m) {
  for (std::size_t v = 0; v < m.num_vertices(); ++v) {
    double* p = &m.positions[3 * v];
    double s = 1 + 0.012 * std::sin(11 * p[0] + 2) * std::cos(9 * p[1]) +
               0.006 * std::sin(23 * p[2] + 5 * p[0]) * std::cos(19 * p[1] + 1);
    for (int k = 0; k < 3; ++k) p[k] *= s;
  }
}

wm::Mesh icosahedron() {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  wm::Mesh m;
  m.positions = {-1, t,  0,  1, t, 0,  -1, -t, 0,  1, -t, 0, 0,  -1, t,  0,  1, t,
                 0,  -1, -t, 0, 1, -t, t,  0,  -1, t, 0,  1, -t, 0,  -1, -t, 0, 1};
  m.faces = {0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4,  11, 10, 2,  10, 7, 6, 7, 1, 8,
             3, 9,  4, 3, 4, 2, 3, 2, 6, 3, 6, 8,  3, 8,  9,  4, 9, 5, 2, 4,  11, 6,  2,  10, 8,  6, 7, 9, 8, 1};
  return m;
}

wm::Mesh test_mesh(int fine_levels) {
  wm::Mesh base = wm::subdivide_midpoint(icosahedron(), 3);
  coarse_shape(base);
  wm::Mesh m = wm::subdivide_midpoint(base, fine_levels);
  bumps(m);
  return m;
}

void print_rate(const char* what, double faces, double secs) {
  std::printf("  %-44s %9.3f s  %12.0f faces/s\n", what, secs, faces / secs);
}

void bench_io(const wm::Mesh& mesh, const std::string& dir) {
  std::printf("io: read + write, %zu faces, %zu vertices\n", mesh.num_faces(), mesh.num_vertices());
  const double nf = double(mesh.num_faces());
  for (wm::Format f : {wm::Format::ply, wm::Format::glb, wm::Format::obj, wm::Format::stl}) {
    wm::Output o = wm::write_mesh(mesh, f);
    std::string path = dir + "/mesh." + wm::format_name(f);
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(o.bytes.data()), std::streamsize(o.bytes.size()));
    std::vector<double> moved;
    double read_s = 1e300, write_s = 1e300;
    for (int rep = 0; rep < 3; ++rep) {
      auto t0 = Clock::now();
      wm::Document d = wm::read_document_file(path);
      read_s = std::min(read_s, seconds_since(t0));
      if (moved.empty()) {
        moved = d.mesh.positions;
        for (double& x : moved) x *= 1.0001;
      }
      t0 = Clock::now();
      wm::Output w = wm::write_document(d, moved);
      write_s = std::min(write_s, seconds_since(t0));
    }
    std::string cmd = "cp '" + path + "' '" + path + ".copy'";
    double cp_s = best_of(3, [&] {
      if (std::system(cmd.c_str()) != 0) std::fprintf(stderr, "cp failed\n");
    });
    std::printf("  %-4s %7.1f MB  read %7.3f s  write %7.3f s  read+write %12.0f faces/s   (cp: %.3f s)\n",
                wm::format_name(f), double(o.bytes.size()) / 1e6, read_s, write_s, nf / (read_s + write_s), cp_s);
  }
}

void bench_multires(const wm::Mesh& mesh) {
  std::printf("multires: %zu faces\n", mesh.num_faces());
  const double nf = double(mesh.num_faces());
  wm::Hierarchy h;
  double t_rec = best_of(3, [&] { h = wm::recover_hierarchy(mesh); });
  print_rate(("recover hierarchy (J = " + std::to_string(h.depth()) + ")").c_str(), nf, t_rec);
  wm::Wavelets w;
  double t_an = best_of(3, [&] { w = wm::analyze_lazy(h, mesh.positions); });
  print_rate("lazy wavelet analysis", nf, t_an);
  std::vector<double> p;
  double t_syn = best_of(3, [&] { p = wm::synthesized_lazy(h, w, mesh.positions); });
  print_rate("lazy wavelet synthesis", nf, t_syn);
  print_rate("analyze + synthesize (recover included)", nf, t_rec + t_an + t_syn);
}

wm::Stream stream_of(const wm::Mesh& mesh) {
  return wm::stream_of_document(wm::read_document(wm::write_mesh(mesh, wm::Format::ply).bytes, "bench.ply"));
}

void bench_watermark(const wm::Mesh& mesh) {
  std::printf("watermark: %zu faces\n", mesh.num_faces());
  const double nf = double(mesh.num_faces());
  wm::Stream s0 = stream_of(mesh);
  wm::Stream s;
  std::vector<double> marked_positions;
  double t_embed = best_of(3, [&] {
    s = s0;
    marked_positions = wm::mark_document(s, "bench key", wm::MarkOptions{}).positions;
  });
  print_rate("embed (normalize, analyze, mark, synthesize)", nf, t_embed);
  wm::Stream marked = s0;
  marked.positions = marked_positions;
  std::unique_ptr<wm::StreamDetector> det;
  double t_setup = best_of(3, [&] { det = std::make_unique<wm::StreamDetector>(marked, wm::DetectStreamOptions{}); });
  wm::Verdict v;
  double t_key = best_of(3, [&] { v = det->detect("bench key"); });
  // The same with the paper's feature (|w|): the residual's k-nearest search is the difference.
  wm::DetectStreamOptions paper_feature;
  paper_feature.detect.feature = wm::Feature::modulus;
  double t_setup_modulus = best_of(3, [&] { wm::StreamDetector d(marked, paper_feature); });
  print_rate("detect: normalize, analyze, build detectors", nf, t_setup);
  print_rate("  the same with --feature modulus", nf, t_setup_modulus);
  print_rate("detect: one key", nf, t_key);
  std::printf("  (detected %s, z = %.2f at level %d, %zu tests)\n", v.detected ? "yes" : "no", v.result.z, v.level,
              v.levels_tried);
  // A 10,000-key scan at one level, as in the paper's false-alarm experiment.
  wm::DetectStreamOptions one;
  one.level = v.level;
  wm::StreamDetector scan(marked, one);
  const std::size_t keys = 10000;
  auto t0 = Clock::now();
  std::vector<char> over(keys);
  wm::parallel_each(keys, [&](std::size_t k) { over[k] = scan.detect(wm::random_key(1, k)).detected; });
  double t_scan = seconds_since(t0);
  std::printf("  %-44s %9.3f s  %12.0f keys/s\n", "10,000-key scan (one level)", t_scan, double(keys) / t_scan);
}

void bench_reference(const wm::Mesh& mesh) {
  std::printf("reference: %zu faces against %zu faces\n", mesh.num_faces(), mesh.num_faces());
  const double nf = double(mesh.num_faces());
  wm::Stream s = stream_of(mesh);
  s.pose = wm::compute_pose(wm::Mesh{s.positions, s.source.mesh.faces});
  s.positions = wm::apply_pose(*s.pose, s.positions);
  wm::analyze_stream(s);
  wm::mark_stream(s, "bench key", wm::MarkOptions{});
  s.positions = wm::positions_in_source_pose(s);
  s.pose.reset();
  wm::Mesh suspect{s.positions, s.source.mesh.faces};
  wm::similarity(suspect, wm::SimilarityOptions{});
  // Another index order: vertex v becomes perm[v], faces reversed.
  const std::size_t nv = suspect.num_vertices();
  std::vector<std::uint32_t> perm(nv);
  for (std::size_t v = 0; v < nv; ++v) perm[v] = std::uint32_t((v * 2654435761u) % nv);
  std::vector<double> moved(3 * nv);
  for (std::size_t v = 0; v < nv; ++v)
    for (int k = 0; k < 3; ++k) moved[3 * perm[v] + std::size_t(k)] = suspect.positions[3 * v + std::size_t(k)];
  std::vector<std::uint32_t> faces(suspect.faces.rbegin(), suspect.faces.rend());
  for (auto& f : faces) f = perm[f];
  suspect = wm::Mesh{moved, faces};
  // CPU time (user + system, every thread) beside the wall time: on a shared machine the wall
  // time measures the load, the CPU time the work.
  auto cpu = [] {
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    return double(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) + 1e-6 * double(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
  };
  std::unique_ptr<wm::Reference> ref;
  double c0 = cpu();
  double t_prep = best_of(1, [&] { ref = std::make_unique<wm::Reference>(s); });
  const double c_prep = cpu() - c0;
  print_rate("prepare REF (once per reference)", nf, t_prep);
  wm::ReferenceResult r;
  c0 = cpu();
  double t_res = best_of(2, [&] { r = ref->resample(suspect, "suspect"); });
  const double c_res = (cpu() - c0) / 2;
  print_rate("align + resample the suspect", nf, t_res);
  wm::DetectStreamOptions o;
  o.normalize = false;
  wm::Verdict v;
  c0 = cpu();
  double t_det = best_of(2, [&] {
    wm::StreamDetector det(ref->resampled_stream(r, "suspect"), ref->hierarchy(),
                           o);  // REF's hierarchy, not recovered again
    v = det.detect("bench key");
  });
  const double c_det = (cpu() - c0) / 2;
  print_rate("detect on the resampled mesh (one key)", nf, t_det);
  print_rate("per suspect (align, resample, detect)", nf, t_res + t_det);
  std::printf("  (CPU time: prepare %.3f s; per suspect %.3f s = align + resample %.3f s + detect %.3f s)\n", c_prep,
              c_res + c_det, c_res, c_det);
  std::printf("  (ICP %d iterations, residual %.3g, resampled %.4f; detected %s, z = %.2f at level %d)\n",
              r.alignment.iterations, r.alignment.residual, r.resampling.share(), v.detected ? "yes" : "no", v.result.z,
              v.level);
}

void bench_attacks(const wm::Mesh& mesh) {
  std::printf("attacks: %zu faces\n", mesh.num_faces());
  const double nf = double(mesh.num_faces());
  wm::Mesh m = mesh;
  double t_taubin = best_of(3, [&] {
    m = mesh;
    wm::taubin_smooth(m, wm::TaubinOptions{0.6307, -0.6352, 10});
  });
  print_rate("taubin, 10 iterations (adjacency included)", nf, t_taubin);
  double t_noise = best_of(3, [&] {
    m = mesh;
    wm::add_noise(m, wm::NoiseOptions{0.1, wm::NoiseScale::edge, wm::NoiseDistribution::uniform, 3});
  });
  print_rate("noise, uniform, 0.1 of the mean edge", nf, t_noise);
}

// The wm-embed program beside this one (argv[0]'s folder).
std::string sibling_tool(const char* argv0, const char* name) {
  std::string self = argv0;
  auto slash = self.find_last_of('/');
  return (slash == std::string::npos ? std::string(".") : self.substr(0, slash)) + "/" + name;
}

void bench_bulk(const std::string& embed, const std::string& dir, bool quick) {
  const int files = 51;
  std::string list;
  double faces = 0, bytes = 0;
  wm::Mesh base = wm::subdivide_midpoint(icosahedron(), 3);
  coarse_shape(base);
  for (int i = 0; i < files; ++i) {
    wm::Mesh m = wm::subdivide_midpoint(base, 1 + i % (quick ? 2 : 3));
    bumps(m);
    // A different stretch per file, so that no two files are the same.
    for (std::size_t v = 0; v < m.num_vertices(); ++v) m.positions[3 * v] *= 1.0 + 0.01 * i;
    wm::Output o = wm::write_mesh(m, wm::Format::glb);
    std::string path = dir + "/lib/asset" + std::to_string(i) + ".glb";
    if (i == 0 && std::system(("mkdir -p '" + dir + "/lib'").c_str()) != 0) std::fprintf(stderr, "mkdir failed\n");
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(o.bytes.data()), std::streamsize(o.bytes.size()));
    list += " '" + path + "'";
    faces += double(m.num_faces());
    bytes += double(o.bytes.size());
  }
  std::printf("bulk: %d GLBs, %.0f faces in all (%.1f MB), marked by %s --out-dir\n", files, faces, bytes / 1e6,
              embed.c_str());
  for (int threads : {1, 2}) {
    std::string cmd = "'" + embed + "' -q --key 'bench key' --threads " + std::to_string(threads) + " --out-dir '" +
                      dir + "/marked'" + list;
    bool ok = true;
    double t = best_of(3, [&] { ok = ok && std::system(cmd.c_str()) == 0; });
    if (!ok) {
      std::printf("  wm-embed failed (is it built beside wm-bench?)\n");
      return;
    }
    std::printf("  %d thread%s %28s %9.3f s  %8.1f files/s  %12.0f faces/s\n", threads, threads == 1 ? " " : "s", "", t,
                double(files) / t, faces / t);
  }
}

}  // namespace

// Flips every third edge shared by two faces not flipped yet: no vertex of valence 6 left regular.
wm::Mesh irregular(wm::Mesh m) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::size_t> owner;
  std::vector<char> touched(m.num_faces(), 0);
  std::size_t count = 0;
  for (std::size_t f = 0; f < m.num_faces(); ++f)
    for (std::size_t k = 0; k < 3; ++k) {
      const std::uint32_t a = m.faces[3 * f + k], b = m.faces[3 * f + (k + 1) % 3];
      auto it = owner.find({b, a});
      if (it == owner.end()) {
        owner[{a, b}] = f;
        continue;
      }
      const std::size_t g = it->second;
      if (touched[f] || touched[g] || (count++ % 3) != 0) continue;
      const std::uint32_t c = m.faces[3 * f + (k + 2) % 3];
      std::uint32_t d = 0;
      for (std::size_t q = 0; q < 3; ++q)
        if (m.faces[3 * g + q] != a && m.faces[3 * g + q] != b) d = m.faces[3 * g + q];
      const std::uint32_t nf[6] = {a, d, c, d, b, c};
      for (std::size_t q = 0; q < 3; ++q) m.faces[3 * f + q] = nf[q], m.faces[3 * g + q] = nf[3 + q];
      touched[f] = touched[g] = 1;
    }
  return m;
}

void bench_remesh(const std::string& input) {
  wm::Document doc;
  if (input.empty()) {
    wm::Output o = wm::write_mesh(irregular(test_mesh(3)), wm::Format::ply);
    doc = wm::read_document(std::move(o.bytes), "irregular test mesh");
  } else {
    doc = wm::read_document_file(input);
  }
  wm::RemeshOptions options;
  options.levels = 5;
  const auto t0 = Clock::now();
  const wm::RemeshResult r = wm::remesh_rewrite(doc, options);
  const double s = seconds_since(t0);
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  std::printf(
      "remesh   %s: %zu faces -> %zu faces (J = 5, base %zu): %.2f s, %.2f s per 100k input faces "
      "(features %.2f, simplify %.2f, split %.2f, map %.2f, smooth %.2f, rewrite %.2f); peak RSS %.0f MB\n",
      doc.name.c_str(), doc.mesh.num_faces(), r.mesh.num_faces(),
      r.components.empty() ? std::size_t(0) : r.components[0].base_faces, s, s * 1e5 / double(doc.mesh.num_faces()),
      r.times.features, r.times.simplify, r.times.split, r.times.map, r.times.smooth, r.times.rewrite,
      double(ru.ru_maxrss) / 1024);
}

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // figures appear as they are measured
  bool quick = false;
  int threads = 0;
  std::string remesh_input;
  std::vector<std::string> sections;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--quick") quick = true;
    else if (a == "--threads" && i + 1 < argc) threads = std::atoi(argv[++i]);
    else if (a == "--remesh-input" && i + 1 < argc) remesh_input = argv[++i];
    else if (a == "--version") {
      std::printf("wm-bench %s\n", WM_VERSION);
      return 0;
    } else if (a == "--help") {
      std::printf(
          "usage: wm-bench [--quick] [--threads N] [--version] [--remesh-input FILE] [io] [multires] [watermark] [attacks] [bulk] [remesh] [reference]\n");
      return 0;
    } else sections.push_back(a);
  }
  auto want = [&](const char* s) {
    if (sections.empty()) return true;
    for (auto& x : sections)
      if (x == s) return true;
    return false;
  };
  wm::ThreadLimit limit(threads);
  std::printf("wm-bench: %d hardware threads, using %s\n", wm::hardware_threads(),
              threads > 0 ? std::to_string(threads).c_str() : "all");
  wm::Mesh mesh = test_mesh(quick ? 3 : 5);
  char tmpl[] = "/tmp/wm-bench-XXXXXX";
  std::string dir = mkdtemp(tmpl);
  if (want("io")) bench_io(mesh, dir);
  if (want("multires")) bench_multires(mesh);
  if (want("watermark")) bench_watermark(mesh);
  if (want("attacks")) bench_attacks(mesh);
  if (want("reference")) bench_reference(mesh);
  if (want("bulk")) bench_bulk(sibling_tool(argv[0], "wm-embed"), dir, quick);
  if (want("remesh")) bench_remesh(remesh_input);
  std::system(("rm -rf '" + dir + "'").c_str());
  return 0;
}
