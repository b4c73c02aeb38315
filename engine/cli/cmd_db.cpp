// calfree db stats | export | merge: look into database files and combine them
// (learning/include/calfree/learning/database_tools.hpp does the work).
//
//   calfree db stats DB [--check] [--json]       cells, samples, coverage, spread, meta
//   calfree db export DB [--csv | --json] [-o FILE]   one row per cell, in key order
//   calfree db merge A B -o C [--json]           weighted by counts; C must not exist
//   calfree db migrate DB [--json]               an older schema to this calfree's, in place
//
// A file that is not a calfree database, is damaged, or (merge) does not match the other is
// refused with its one-line reason and exit status 2; nothing is written.
#include "commands.hpp"

#include <calfree/learning/database_tools.hpp>

#include <cstdio>
#include <fstream>

namespace calfree::cli {
namespace {

// Refusals are bad input (exit 2), as for a bad config.
template <typename F>
int refusals_are_usage_errors(F&& f) {
  try {
    return f();
  } catch (const DatabaseRefused& e) {
    throw UsageError(e.what());
  }
}

}  // namespace

void add_db_command(CLI::App& app, Runner& runner) {
  auto* db = app.add_subcommand("db", "Look into database files: stats, export, merge, migrate");
  db->require_subcommand(1);

  struct MigrateOptions {
    std::string path;
    bool json = false;
  };
  auto mig = std::make_shared<MigrateOptions>();
  auto* migrate = db->add_subcommand(
      "migrate",
      "Convert a database of an older schema version to this calfree's, in place, in one "
      "transaction (a file already there is left as it is)");
  migrate->add_option("DB", mig->path, "database file")->required();
  migrate->add_flag("--json", mig->json, "print {path, from, to} as JSON");
  migrate->callback([&runner, mig] {
    runner = [mig] {
      return refusals_are_usage_errors([&] {
        const int from = DatabaseFile::migrate(mig->path);
        if (mig->json)
          print_json({{"path", mig->path}, {"from", from}, {"to", kDatabaseSchemaVersion}});
        else if (from == kDatabaseSchemaVersion)
          std::printf("%s: schema version %d already; nothing to do\n", mig->path.c_str(), from);
        else
          std::printf("%s: migrated from schema version %d to %d\n", mig->path.c_str(), from,
                      kDatabaseSchemaVersion);
        return 0;
      });
    };
  });

  struct StatsOptions {
    std::string path;
    bool check = false;
    bool json = false;
  };
  auto so = std::make_shared<StatsOptions>();
  auto* stats = db->add_subcommand(
      "stats", "Cells, samples, coverage of the key space, spread of the samples, meta values");
  stats->add_option("DB", so->path, "database file")->required();
  stats->add_flag("--check", so->check, "also run SQLite's full integrity check (slow)");
  stats->add_flag("--json", so->json, "print the statistics as JSON");
  stats->callback([&runner, so] {
    runner = [so] {
      return refusals_are_usage_errors([&] {
        const DatabaseFile file = DatabaseFile::open_existing(so->path);
        if (so->check) file.check_integrity();
        const DatabaseStats s = database_stats(file);
        if (so->json)
          print_json(to_json(s));
        else
          std::fputs(to_text(s).c_str(), stdout);
        return 0;
      });
    };
  });

  struct ExportOptions {
    std::string path, out;
    bool csv = false, json = false;
  };
  auto eo = std::make_shared<ExportOptions>();
  auto* exp = db->add_subcommand(
      "export", "Every cell, one row each in key order (two equal databases diff clean)");
  exp->add_option("DB", eo->path, "database file")->required();
  auto* csv = exp->add_flag("--csv", eo->csv, "CSV (the default)");
  auto* json = exp->add_flag("--json", eo->json, "a JSON array of cell objects");
  csv->excludes(json);
  exp->add_option("-o,--output", eo->out, "write to FILE instead of standard output");
  exp->callback([&runner, eo] {
    runner = [eo] {
      return refusals_are_usage_errors([&] {
        const Database db = DatabaseFile::open_existing(eo->path).load();
        std::ofstream file;
        if (!eo->out.empty()) {
          file.open(eo->out, std::ios::binary | std::ios::trunc);
          if (!file) throw UsageError("--output: cannot write " + eo->out);
        }
        std::ostream& out = eo->out.empty() ? std::cout : file;
        if (eo->json)
          out << cells_json(db).dump(2) << "\n";
        else
          write_csv(db, out);
        out.flush();
        if (!out) throw std::runtime_error("export: writing failed");
        return 0;
      });
    };
  });

  struct MergeOptions {
    std::string a, b, out;
    bool json = false;
  };
  auto mo = std::make_shared<MergeOptions>();
  auto* merge = db->add_subcommand(
      "merge", "Merge two databases of the same grid and camera/robot config into a new file");
  merge->add_option("A", mo->a, "first database")->required();
  merge->add_option("B", mo->b, "second database")->required();
  merge->add_option("-o,--output", mo->out, "the new database (must not exist)")->required();
  merge->add_flag("--json", mo->json,
                  "print {a, b, out, cells_a, cells_b, shared, cells, samples}");
  merge->callback([&runner, mo] {
    runner = [mo] {
      return refusals_are_usage_errors([&] {
        const MergeSummary m = merge_files(mo->a, mo->b, mo->out);
        if (mo->json)
          print_json(to_json(m));
        else
          std::fputs(to_text(m).c_str(), stdout);
        return 0;
      });
    };
  });
}

}  // namespace calfree::cli
