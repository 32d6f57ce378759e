// Statements to a Learning Record Store (see lrs.hpp): batches by POST, a batch with a known id
// statement by statement by PUT, retries with a doubling pause.
#include "lapknot/web/lrs.hpp"

#include <httplib.h>

#include <stdexcept>
#include <thread>

#include "lapknot/common/error.hpp"
#include "lapknot/db/report.hpp"

namespace lapknot::web {

namespace {

struct Endpoint {
  std::string scheme_host_port;  // "https://lrs.example.org:8443"
  std::string path;              // "/xapi/statements"
};

Endpoint parse_endpoint(const std::string& url) {
  const auto scheme_end = url.find("://");
  const std::string scheme = scheme_end == std::string::npos ? "" : url.substr(0, scheme_end);
  if (scheme != "http" && scheme != "https") {
    throw InputError("command line", "--lrs", "expects an http(s) URL of the LRS's xAPI endpoint, got '" + url + "'");
  }
  const auto path_start = url.find('/', scheme_end + 3);
  Endpoint endpoint;
  endpoint.scheme_host_port = url.substr(0, path_start);
  std::string path = path_start == std::string::npos ? "" : url.substr(path_start);
  while (!path.empty() && path.back() == '/') path.pop_back();
  endpoint.path = path + "/statements";
  if (endpoint.scheme_host_port.size() <= scheme.size() + 3) {
    throw InputError("command line", "--lrs", "names no host: '" + url + "'");
  }
  return endpoint;
}

bool worth_retrying(const httplib::Result& result) {
  return !result || result->status == 429 || result->status >= 500;
}

class Lrs {
 public:
  explicit Lrs(const LrsOptions& options) : options_(options), endpoint_(parse_endpoint(options.endpoint)),
                                            client_(endpoint_.scheme_host_port) {
    client_.set_connection_timeout(10);
    client_.set_read_timeout(60);
    headers_ = {{"X-Experience-API-Version", "1.0.3"}};
    if (!options.basic_auth.empty()) {
      const auto colon = options.basic_auth.find(':');
      if (colon == std::string::npos) {
        throw InputError("environment", "LAPKNOT_LRS_AUTH", "expects KEY:SECRET (HTTP Basic credentials)");
      }
      client_.set_basic_auth(options.basic_auth.substr(0, colon), options.basic_auth.substr(colon + 1));
    }
  }

  // One request, retried while it fails in a way that may pass.
  httplib::Result request(const std::string& method, const std::string& path, const std::string& body) {
    auto pause = options_.first_pause;
    for (int attempt = 1;; ++attempt) {
      ++summary.requests;
      auto result = method == "POST" ? client_.Post(path, headers_, body, "application/json")
                                     : client_.Put(path, headers_, body, "application/json");
      if (!worth_retrying(result) || attempt >= options_.attempts) return result;
      std::this_thread::sleep_for(pause);
      pause *= 2;
    }
  }

  [[noreturn]] void refused(const httplib::Result& result, const std::string& what) const {
    if (!result) {
      throw InputError("LRS " + options_.endpoint, what,
                       "cannot reach it (" + httplib::to_string(result.error()) + ") after " +
                           std::to_string(options_.attempts) + " attempts; check the URL and that the LRS is up");
    }
    throw InputError("LRS " + options_.endpoint, what,
                     "answered " + std::to_string(result->status) + ": " + result->body.substr(0, 300));
  }

  void send_batch(const nlohmann::json& batch) {
    auto result = request("POST", endpoint_.path, db::export_json_text(batch, -1));
    if (result && (result->status == 200 || result->status == 204)) {
      summary.sent += batch.size();
      return;
    }
    if (!result || result->status != 409) refused(result, "POST statements");
    for (const auto& statement : batch) send_one(statement);
  }

  void send_one(const nlohmann::json& statement) {
    const std::string id = statement.at("id").get<std::string>();
    // The LRS tells a known id from a new one only by its answer: 204 both times.
    auto known = client_.Get(endpoint_.path + "?statementId=" + id, headers_);
    ++summary.requests;
    auto result = request("PUT", endpoint_.path + "?statementId=" + id, db::export_json_text(statement, -1));
    if (result && result->status == 204) {
      ++(known && known->status == 200 ? summary.already_there : summary.sent);
      return;
    }
    if (result && result->status == 409) {
      refused(result, "statement " + id + " (the LRS holds other content under this id)");
    }
    refused(result, "PUT statement " + id);
  }

  LrsSummary summary;

 private:
  LrsOptions options_;
  Endpoint endpoint_;
  httplib::Client client_;
  httplib::Headers headers_;
};

}  // namespace

LrsSummary send_statements(const nlohmann::json& statements, const LrsOptions& options) {
  if (!statements.is_array()) throw std::invalid_argument("send_statements: statements must be a JSON array");
  Lrs lrs(options);
  const std::size_t batch_size = std::max<std::size_t>(options.batch_size, 1);
  for (std::size_t start = 0; start < statements.size(); start += batch_size) {
    nlohmann::json batch = nlohmann::json::array();
    for (std::size_t i = start; i < std::min(statements.size(), start + batch_size); ++i) batch.push_back(statements[i]);
    lrs.send_batch(batch);
  }
  return lrs.summary;
}

}  // namespace lapknot::web
