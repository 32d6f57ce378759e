#pragma once
// Passwords and tokens (libsodium). A password is stored only as libsodium's Argon2id string
// (crypto_pwhash_str: the algorithm, its parameters, a random salt and the hash in one text), which
// verify_password reads back, so hashes made with other costs keep verifying.
#include <string>
#include <string_view>

namespace lapknot::web {

// How expensive a new hash is. kInteractive is libsodium's interactive limits (2 passes over
// 64 MiB; each login costs that once); kMinimum (1 pass, 8 KiB) is for tests only, where dozens of
// logins run, and is never offered by the command line.
enum class PasswordCost { kInteractive, kMinimum };

// Throws InputError("password", ...) for an empty password or one longer than 1024 bytes;
// std::runtime_error when libsodium cannot get the memory.
std::string hash_password(std::string_view password, PasswordCost cost = PasswordCost::kInteractive);
// False for a wrong password and for a hash that is not a libsodium Argon2id string.
bool verify_password(const std::string& hash, std::string_view password);

// `bytes` random bytes (libsodium's CSPRNG) as lowercase hex.
std::string random_token(std::size_t bytes = 32);
// SHA-256 of a session token, as lowercase hex: what the database keeps instead of the token. A
// token is 256 random bits, so a fast hash suffices (nothing to guess); a KDF is for passwords.
std::string token_hash(std::string_view token);
// Compares in time independent of where the texts differ (tokens, CSRF fields).
bool equal_in_constant_time(std::string_view a, std::string_view b);

}  // namespace lapknot::web
