#pragma once
// Sending xAPI statements to a Learning Record Store (xAPI 1.0.3, the Statement resource).
//
// Batched: POST {endpoint}/statements with up to batch_size statements. Idempotent by statement
// id: the ids are deterministic (db/xapi.hpp), and an LRS answers 409 Conflict to a batch holding
// an id it already has, so such a batch is sent again statement by statement with PUT
// ?statementId=ID, where an id stored with the same content is success (204) and one stored with
// other content is an error naming it. Retried: a connection failure, 429 or a 5xx is tried again
// up to `attempts` times, waiting 0.2 s, 0.4 s, 0.8 s ... between. Anything else (401, 400) stops
// with an error naming the LRS, the status and the LRS's own words.
#include <chrono>
#include <string>

#include <nlohmann/json.hpp>

namespace lapknot::web {

struct LrsOptions {
  std::string endpoint;       // e.g. https://lrs.example.org/xapi (".../statements" is appended)
  std::string basic_auth;     // "key:secret" for HTTP Basic; empty: none
  std::size_t batch_size = 50;
  int attempts = 4;
  std::chrono::milliseconds first_pause{200};
};

struct LrsSummary {
  std::size_t sent = 0;           // stored by this call
  std::size_t already_there = 0;  // the LRS had them (same id and content)
  int requests = 0;
};

// Throws InputError: naming --lrs for a bad endpoint; naming the LRS for a refusal, or when it
// cannot be reached after every attempt (like a database server that is down: exit 3).
LrsSummary send_statements(const nlohmann::json& statements, const LrsOptions& options);

}  // namespace lapknot::web
