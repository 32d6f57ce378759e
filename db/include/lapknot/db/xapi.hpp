#pragma once
// xAPI 1.0.3 statements, one per attempt, for a learning record store.
//
// Identifiers are deterministic: statement ids and registrations are name-based UUIDs (version 5,
// SHA-1) of the attempt and the version of its result, so exporting twice gives the same statements
// and an LRS can deduplicate them. Devices appear by kind only (no local paths or hosts). Activity
// ids are IRIs under activity_base:
//   <base>/curricula/<name>/<version>                      (context parent)
//   <base>/curricula/<name>/<version>/exercises/<exercise> (object)
// with each segment percent-encoded.
#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "lapknot/db/database.hpp"

namespace lapknot::db {

struct XapiOptions {
  std::string activity_base = "https://lapknot.example.org/xapi";
  std::string account_home_page = "https://lapknot.example.org";  // actor.account.homePage
};

// Statements for every attempt of the cohort's trainees, oldest first, each with the attempt's
// current result. A rescore or an override makes a new version of the result, and a statement id
// names the version: the attempt's statement id changes with its effective score.
nlohmann::json xapi_statements(Database& database, const std::string& cohort, const XapiOptions& options = {});
// The voiding statements (verb voided, object a StatementRef) of every earlier version's statement
// of the cohort's attempts, as xAPI 1.0.3 asks of a statement that was superseded: the statement as
// recorded is voided by a rescore or an override, a rescore by a later one or an override, an
// override by a later override. Deterministic ids, so sending them twice voids once.
nlohmann::json xapi_voiding_statements(Database& database, const std::string& cohort, const XapiOptions& options = {});

// ISO 8601 duration with hundredths of a second, as xAPI asks: 112.3 s -> "PT1M52.30S".
std::string iso8601_duration(double seconds);

// RFC 3986 percent-encoding of one path segment (unreserved characters kept).
std::string percent_encode(std::string_view text);

std::array<std::uint8_t, 20> sha1(std::string_view data);
// RFC 4122 name-based UUID, version 5, in the 8-4-4-4-12 lowercase hex form.
std::string uuid_v5(const std::array<std::uint8_t, 16>& name_space, std::string_view name);
// The RFC 4122 URL namespace, 6ba7b811-9dad-11d1-80b4-00c04fd430c8.
extern const std::array<std::uint8_t, 16> kUrlNamespace;
// The RFC 4122 DNS namespace, 6ba7b810-9dad-11d1-80b4-00c04fd430c8 (used by the test vectors).
extern const std::array<std::uint8_t, 16> kDnsNamespace;

}  // namespace lapknot::db
