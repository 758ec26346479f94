# hotfire::auth: what a token is to Hotfire outside the wire: its SHA-256, which a tenants file
# stores instead of the token. hotfired compares against it (server/src/tenants.cc) and
# `hotfire tenants hash-token` prints it, so the CLI links this and not the whole server.
hotfire_add_library(auth)
target_link_libraries(hotfire_auth PRIVATE absl::strings OpenSSL::Crypto)
