#include "lapknot/web/password.hpp"

#include <sodium.h>

#include <array>
#include <stdexcept>
#include <vector>

#include "lapknot/common/error.hpp"

namespace lapknot::web {

namespace {

constexpr std::size_t kMaxPasswordBytes = 1024;

void ensure_sodium() {
  // sodium_init is thread-safe and idempotent (returns 1 when already initialised).
  if (sodium_init() < 0) throw std::runtime_error("libsodium: sodium_init failed");
}

}  // namespace

std::string hash_password(std::string_view password, PasswordCost cost) {
  ensure_sodium();
  if (password.empty()) throw InputError("password", "password", "must not be empty");
  if (password.size() > kMaxPasswordBytes) {
    throw InputError("password", "password", "must be at most " + std::to_string(kMaxPasswordBytes) + " bytes");
  }
  const bool minimum = cost == PasswordCost::kMinimum;
  const unsigned long long ops = minimum ? crypto_pwhash_OPSLIMIT_MIN : crypto_pwhash_OPSLIMIT_INTERACTIVE;
  const std::size_t memory = minimum ? crypto_pwhash_MEMLIMIT_MIN : crypto_pwhash_MEMLIMIT_INTERACTIVE;
  char hash[crypto_pwhash_STRBYTES];
  // crypto_pwhash_str is Argon2id in libsodium >= 1.0.15 (crypto_pwhash_ALG_DEFAULT).
  if (crypto_pwhash_str(hash, password.data(), password.size(), ops, memory) != 0) {
    throw std::runtime_error("libsodium: crypto_pwhash_str ran out of memory");
  }
  return hash;
}

bool verify_password(const std::string& hash, std::string_view password) {
  ensure_sodium();
  if (hash.rfind("$argon2id$", 0) != 0 || password.size() > kMaxPasswordBytes) return false;
  return crypto_pwhash_str_verify(hash.c_str(), password.data(), password.size()) == 0;
}

std::string random_token(std::size_t bytes) {
  ensure_sodium();
  std::vector<unsigned char> raw(bytes);
  randombytes_buf(raw.data(), raw.size());
  std::string hex(bytes * 2 + 1, '\0');
  sodium_bin2hex(hex.data(), hex.size(), raw.data(), raw.size());
  hex.pop_back();
  return hex;
}

std::string token_hash(std::string_view token) {
  ensure_sodium();
  std::array<unsigned char, crypto_hash_sha256_BYTES> digest{};
  crypto_hash_sha256(digest.data(), reinterpret_cast<const unsigned char*>(token.data()), token.size());
  std::string hex(digest.size() * 2 + 1, '\0');
  sodium_bin2hex(hex.data(), hex.size(), digest.data(), digest.size());
  hex.pop_back();
  return hex;
}

bool equal_in_constant_time(std::string_view a, std::string_view b) {
  if (a.size() != b.size() || a.empty()) return false;
  return sodium_memcmp(a.data(), b.data(), a.size()) == 0;
}

}  // namespace lapknot::web
