#pragma once
/// @file cli_parse.hpp
/// How every imavm executable ends its command-line parsing (CLI11): --help and --version print
/// and exit 0; a usage error prints "PROGRAM: MESSAGE" and "(try PROGRAM --help)" on stderr and
/// exits 2 (bad input), before anything is written.

#include <CLI/CLI.hpp>
#include <cstdio>

namespace imavm::apps {

/// Parses argv into `app`. Returns -1 to go on, else the exit code to return.
inline int parse_command_line(CLI::App& app, int argc, char** argv, const char* program) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "%s: %s\n(try %s --help)\n", program, e.what(), program);
    return 2;
  }
  return -1;
}

}  // namespace imavm::apps
