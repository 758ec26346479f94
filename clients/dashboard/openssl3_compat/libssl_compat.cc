// libssl_compat: a shared library named libssl.so that gives Debian 12's civetweb 1.15 the one
// OpenSSL 1.1 name it needs and OpenSSL 3 no longer exports.
//
// civetweb loads OpenSSL at run time: dlopen("libssl.so") and dlsym() of each function by name.
// OpenSSL 3 renamed SSL_get_peer_certificate to SSL_get1_peer_certificate (the old name is a
// macro in the headers only), so civetweb's pointer for it is null and the first HTTPS request
// crashes. hotfire-dashboard links this library; its SONAME is "libssl.so", so civetweb's
// dlopen("libssl.so") finds it already loaded (the dynamic loader matches sonames of loaded
// objects) and dlsym() on it searches this library and then its dependency, the real libssl.so.3,
// for every other name. Nothing else in the process sees a difference: this library exports the
// single symbol below.
#include <openssl/ssl.h>

// OpenSSL 3's ssl.h maps the old name onto the new one with a macro; without this the function
// below would be named SSL_get1_peer_certificate and interpose (and call) itself.
#undef SSL_get_peer_certificate

extern "C" {

// OpenSSL 1.1's SSL_get_peer_certificate: the peer's certificate with its reference count
// incremented (the caller frees it), exactly what SSL_get1_peer_certificate returns.
__attribute__((visibility("default"))) X509* SSL_get_peer_certificate(const SSL* ssl) {
  return SSL_get1_peer_certificate(ssl);
}

}  // extern "C"
