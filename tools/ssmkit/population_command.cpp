// ssmkit population --count N --seed S --out DIR [--pathologies] [--per-pathology K]
//                   [--size-model norms|who] [--min-frequency n] [--max-frequency n] [--threads T]
// Writes a synthetic infant neurocranium population (src/population/population.h): per instance a
// PLY mesh, landmarks JSON, regions JSON and a ground-truth correspondence PLY, and a manifest.
#include <sys/stat.h>

#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "commands.h"
#include "common/argument_parser.h"
#include "core/diagnostics.h"
#include "core/file_io.h"
#include "core/thread_pool.h"
#include "population/population.h"
#include "population/population_files.h"
#include "json_text.h"

namespace ssmkit {
namespace {

using ssm::cranio::Pathology;

void usage(FILE* out) {
  std::fprintf(
      out,
      "usage: ssmkit population --count N --seed S --out DIR [--pathologies]\n"
      "                         [--per-pathology K] [--size-model norms|who]\n"
      "                         [--min-frequency n] [--max-frequency n] [--threads T]\n"
      "\n"
      "Generates N synthetic healthy infant neurocrania (1-24 months; no public infant\n"
      "skull data is available, see docs/cranio-population.md) and, with --pathologies,\n"
      "K variants of each of scaphocephaly, trigonocephaly, brachycephaly, anterior and\n"
      "posterior plagiocephaly, each paired with a healthy instance of the population.\n"
      "Per instance DIR/<id>.ply (mesh, mm), <id>.landmarks.json, <id>.regions.json and\n"
      "<id>.truth.ply (ground-truth correspondence: each vertex at its canonical direction\n"
      "on the unit sphere; for evaluation only), plus DIR/manifest.json.\n"
      "\n"
      "  --count N            healthy instances, 1..10000\n"
      "  --seed S             unsigned 64-bit seed; same seed, same bytes\n"
      "  --out DIR            output directory (created if missing)\n"
      "  --pathologies        add the pathological variants\n"
      "  --per-pathology K    variants per pathology (default 2, 1..1000)\n"
      "  --size-model M       norms (default): width/length/height/CI from the published\n"
      "                       infant norms; who: head circumference from the WHO centiles\n"
      "  --min-frequency n    geodesic sphere frequency range (default 40..52: ~12k-21k\n"
      "  --max-frequency n    vertices per instance), 8..120\n"
      "  --threads T          worker threads (default: all cores)\n");
}

struct Job {
  ssm::cranio::InstanceParameters parameters;
  std::string id;
  int paired_with = -1;  // index of the healthy job, for pathological variants
  // Results.
  ssm::Status status = ssm::Status::kOk;
  std::string error;
  ssm::cranio::Measurements measurements;
  double head_circumference_z = 0;
  double interfrontal_angle = 0;
  size_t vertex_count = 0, face_count = 0;
  double scale[3] = {1, 1, 1};
};

struct RunContext {
  ssm::cranio::PopulationOptions options;
  std::vector<Job>* jobs;
  const char* directory;
};

void run_jobs(void* user, size_t begin, size_t end, unsigned /*worker*/) {
  RunContext& context = *static_cast<RunContext*>(user);
  for (size_t i = begin; i < end; ++i) {
    Job& job = (*context.jobs)[i];
    ssm::Diagnostics diag;
    ssm::cranio::Instance instance;
    job.status = ssm::cranio::generate_instance(context.options, job.parameters, &instance, diag);
    if (job.status == ssm::Status::kOk) {
      job.status =
          ssm::cranio::write_instance_files(instance, context.directory, job.id.c_str(), diag);
    }
    if (job.status != ssm::Status::kOk) {
      job.error = diag.message();
      continue;
    }
    job.measurements = instance.measurements;
    job.head_circumference_z = instance.head_circumference_z;
    job.interfrontal_angle = instance.interfrontal_angle;
    job.vertex_count = instance.mesh.vertex_count();
    job.face_count = instance.mesh.face_count();
    for (int k = 0; k < 3; ++k) job.scale[k] = instance.scale[k];
  }
}

std::string manifest_json(const RunContext& context, uint64_t count, bool pathologies,
                          uint64_t per_pathology) {
  const ssm::cranio::PopulationOptions& o = context.options;
  const ssm::cranio::InfantNorms& n = ssm::cranio::kInfantNorms;
  std::string out =
      "{\n  \"version\": " + json_string(SSM_VERSION_STRING_FROM_BUILD) +
      ",\n  \"generator\": \"ssmkit population\",\n  \"synthetic\": true" +
      ",\n  \"seed\": " + std::to_string(o.seed) + ",\n  \"count\": " + std::to_string(count) +
      ",\n  \"pathologies\": " + (pathologies ? "true" : "false") +
      ",\n  \"per_pathology\": " + std::to_string(pathologies ? per_pathology : 0) +
      ",\n  \"size_model\": " +
      (o.size_model == ssm::cranio::SizeModel::kPublishedNorms ? "\"norms\"" : "\"who\"") +
      ",\n  \"min_frequency\": " + std::to_string(o.min_frequency) +
      ",\n  \"max_frequency\": " + std::to_string(o.max_frequency) +
      ",\n  \"norms\": {\"width\": [" + json_number(n.width_mean) + ", " + json_number(n.width_sd) +
      "], \"length\": [" + json_number(n.length_mean) + ", " + json_number(n.length_sd) +
      "], \"height\": [" + json_number(n.height_mean) + ", " + json_number(n.height_sd) +
      "], \"cephalic_index\": [" + json_number(n.cephalic_index_mean) + ", " +
      json_number(n.cephalic_index_sd) +
      "], \"head_circumference\": "
      "\"WHO 2006 centiles by month and sex\"}" +
      ",\n  \"correspondence\": \"<id>.truth.ply: vertex i at the canonical unit-"
      "sphere direction of mesh vertex i\",\n  \"instances\": [\n";
  const std::vector<Job>& jobs = *context.jobs;
  for (size_t i = 0; i < jobs.size(); ++i) {
    const Job& job = jobs[i];
    const ssm::cranio::InstanceParameters& p = job.parameters;
    const bool healthy = p.pathology == Pathology::kNone;
    out += "    {\"id\": " + json_string(job.id.c_str()) +
           ", \"kind\": " + (healthy ? "\"healthy\"" : "\"pathological\"") +
           ", \"pathology\": " + json_string(ssm::cranio::pathology_name(p.pathology)) +
           ", \"fused_suture\": " + json_string(ssm::cranio::pathology_suture(p.pathology)) +
           ", \"paired_with\": " +
           (job.paired_with >= 0 ? json_string(jobs[job.paired_with].id.c_str()) : "null") +
           ", \"side\": " + (healthy ? "null" : (p.side > 0 ? "\"left\"" : "\"right\"")) +
           ", \"severity\": " + (healthy ? "null" : json_number(p.severity)) +
           ",\n     \"files\": {\"mesh\": " + json_string((job.id + ".ply").c_str()) +
           ", \"landmarks\": " + json_string((job.id + ".landmarks.json").c_str()) +
           ", \"regions\": " + json_string((job.id + ".regions.json").c_str()) +
           ", \"correspondence\": " + json_string((job.id + ".truth.ply").c_str()) + "}" +
           ",\n     \"index\": " + std::to_string(p.index) +
           ", \"age_months\": " + json_number(p.age_months) +
           ", \"sex\": " + (p.sex == ssm::cranio::Sex::kFemale ? "\"F\"" : "\"M\"") +
           ", \"vertex_count\": " + std::to_string(job.vertex_count) +
           ", \"face_count\": " + std::to_string(job.face_count) +
           ", \"frequency\": " + std::to_string(p.frequency) +
           ",\n     \"parameters\": {\"target_width\": " + json_number(p.target_width) +
           ", \"target_length\": " + json_number(p.target_length) +
           ", \"target_height\": " + json_number(p.target_height) +
           ", \"target_head_circumference\": " +
           (p.target_head_circumference > 0 ? json_number(p.target_head_circumference) : "null") +
           ", \"axis_scale\": [" + json_number(job.scale[0]) + ", " + json_number(job.scale[1]) +
           ", " + json_number(job.scale[2]) + "]}" +
           ",\n     \"measurements\": " + ssm::cranio::measurements_json(job.measurements) +
           ",\n     \"head_circumference_who_z\": " + json_number(job.head_circumference_z) +
           ",\n     \"interfrontal_angle_deg\": " + json_number(job.interfrontal_angle) + "}";
    out += i + 1 < jobs.size() ? ",\n" : "\n";
  }
  return out + "  ]\n}\n";
}

}  // namespace

int population_command(int argc, char** argv) {
  uint64_t count = 0, seed = 0, per_pathology = 2, threads = 0;
  bool have_count = false, have_seed = false, pathologies = false;
  const char* out_dir = nullptr;
  ssm::cranio::PopulationOptions options;
  ssmtools::ArgumentParser parser;
  parser.custom("--count", [&](const char* text, std::string* error) {
    have_count = true;
    return ssmtools::parse_decimal_uint(text, 1, 10000, "--count", &count, error);
  });
  parser.custom("--seed", [&](const char* text, std::string* error) {
    have_seed = true;
    return ssmtools::parse_decimal_uint(text, 0, UINT64_MAX, "--seed", &seed, error);
  });
  parser.value("--out", &out_dir);
  parser.flag("--pathologies", &pathologies);
  parser.whole("--per-pathology", 1, 1000, &per_pathology);
  parser.whole("--threads", 0, 64, &threads);
  parser.whole("--min-frequency", 8, 120, &options.min_frequency);
  parser.whole("--max-frequency", 8, 120, &options.max_frequency);
  parser.custom("--size-model", [&options](const char* text, std::string* error) {
    if (std::strcmp(text, "norms") == 0) {
      options.size_model = ssm::cranio::SizeModel::kPublishedNorms;
    } else if (std::strcmp(text, "who") == 0) {
      options.size_model = ssm::cranio::SizeModel::kWhoHeadCircumference;
    } else {
      *error = std::string("--size-model '") + text + "' is not 'norms' or 'who'";
      return false;
    }
    return true;
  });
  switch (parser.parse_or_report("ssmkit population", argc, argv)) {
    case ssmtools::ArgumentParser::Outcome::kHelp: usage(stdout); return kExitOk;
    case ssmtools::ArgumentParser::Outcome::kError:
      if (parser.stopped_at_unknown()) usage(stderr);
      return kExitUsage;
    case ssmtools::ArgumentParser::Outcome::kOk: break;
  }
  if (!have_count || !have_seed || out_dir == nullptr) {
    std::fprintf(stderr, "ssmkit population: --count, --seed and --out are required\n");
    usage(stderr);
    return kExitUsage;
  }
  if (options.min_frequency > options.max_frequency) {
    std::fprintf(stderr, "ssmkit population: --min-frequency %d is above --max-frequency %d\n",
                 options.min_frequency, options.max_frequency);
    return kExitUsage;
  }
  options.seed = seed;
  if (mkdir(out_dir, 0755) != 0 && errno != EEXIST) {
    std::fprintf(stderr, "ssmkit population: cannot create directory %s: %s\n", out_dir,
                 std::strerror(errno));
    return kExitDataError;
  }
  struct stat info;
  if (stat(out_dir, &info) != 0 || !S_ISDIR(info.st_mode)) {
    std::fprintf(stderr, "ssmkit population: %s is not a directory\n", out_dir);
    return kExitDataError;
  }

  std::vector<Job> jobs;
  ssm::Diagnostics diag;
  for (uint64_t i = 0; i < count; ++i) {
    Job job;
    if (ssm::cranio::sample_instance_parameters(options, static_cast<uint32_t>(i), &job.parameters,
                                                diag) != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit population: %s\n", diag.message());
      return kExitUsage;
    }
    char id[32];
    std::snprintf(id, sizeof id, "healthy_%04" PRIu64, i);
    job.id = id;
    jobs.push_back(std::move(job));
  }
  if (pathologies) {
    size_t next_healthy = 0;
    for (int p = 1; p < ssm::cranio::kPathologyCount; ++p) {
      const Pathology pathology = static_cast<Pathology>(p);
      for (uint64_t k = 0; k < per_pathology; ++k) {
        const size_t healthy = next_healthy++ % count;
        Job job;
        if (ssm::cranio::pathological_parameters(options, jobs[healthy].parameters, pathology,
                                                 static_cast<uint32_t>(k), &job.parameters,
                                                 diag) != ssm::Status::kOk) {
          std::fprintf(stderr, "ssmkit population: %s\n", diag.message());
          return kExitDataError;
        }
        char id[64];
        std::snprintf(id, sizeof id, "%s_%02" PRIu64 "_of_%04zu",
                      ssm::cranio::pathology_name(pathology), k, healthy);
        job.id = id;
        job.paired_with = static_cast<int>(healthy);
        jobs.push_back(std::move(job));
      }
    }
  }

  ssm::ThreadPool pool;
  if (pool.start(static_cast<unsigned>(threads), diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit population: %s\n", diag.message());
    return kExitDataError;
  }
  RunContext context{options, &jobs, out_dir};
  pool.parallel_for(jobs.size(), 1, run_jobs, &context);
  for (const Job& job : jobs) {
    if (job.status != ssm::Status::kOk) {
      std::fprintf(stderr, "ssmkit population: instance %s: %s\n", job.id.c_str(),
                   job.error.c_str());
      return kExitDataError;
    }
  }
  const std::string manifest_path = std::string(out_dir) + "/manifest.json";
  if (ssm::write_file_atomically(manifest_path.c_str(),
                                 manifest_json(context, count, pathologies, per_pathology),
                                 diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "ssmkit population: %s\n", diag.message());
    return kExitDataError;
  }
  std::printf("wrote %zu instances (%" PRIu64 " healthy) and %s\n", jobs.size(), count,
              manifest_path.c_str());
  return kExitOk;
}

}  // namespace ssmkit
