#pragma once
// DDS Security for the lab: who may publish and subscribe what, written down once from the topic
// table (docs/topics.md's Publisher and Subscribers columns, topics.hpp's names), and the
// governance and permissions documents made from it.
//
// `airhockey security documents` writes the documents; deploy/security/make-pki.sh makes the
// certificates and signs the documents (docs/deployment.md, "DDS Security"). A participant runs
// secured when its profile names the builtin plugins (airhockey.participant.secure,
// airhockey.participant.udp.secure); the files come from the security folder
// (AIRHOCKEY_DDS_SECURITY_DIR or --dds-security), laid out as security_files() says.
#include <string>
#include <vector>

namespace airhockey::dds::access {

/// One certificate and one permissions document: a service, or a group of tools.
struct Identity {
  std::string name;                    ///< the certificate's common name, e.g. "safety"
  std::vector<std::string> programs;   ///< the programs (their service names) that run with it
  std::vector<std::string> publish;    ///< topic names; "*" for every topic
  std::vector<std::string> subscribe;  ///< topic names; "*" for every topic
  bool test_only = false;              ///< made only with --test-identities (tests, benchmarks)
  std::string purpose;                 ///< one line for people
};

/// Every identity of the lab, services first. Every service also publishes the heartbeat.
const std::vector<Identity>& identities();

/// The identity named `name`, or nullptr.
const Identity* find_identity(const std::string& name);

/// The identity a program runs with by default: the one that lists it, else nullptr.
const Identity* identity_of_program(const std::string& program);

/// The organisation and country of the lab's certificates; the subject is
/// "/C=<country>/O=<organisation>/CN=<identity>" in openssl's order.
struct Subject {
  std::string country = "DE";
  std::string organisation = "AirHockeyLab";
};

/// The subject as the permissions document must name it: RFC 2253 order, the reverse of
/// openssl's -subj ("CN=safety, O=AirHockeyLab, C=DE"). In openssl's order Fast DDS 2.9 fails
/// participant creation without saying why.
std::string subject_name(const std::string& identity, const Subject& subject = {});

/// The openssl -subj argument of the identity's certificate ("/C=DE/O=AirHockeyLab/CN=safety").
std::string openssl_subject(const std::string& identity, const Subject& subject = {});

/// Domain ids a document covers, inclusive.
struct DomainRange {
  int min = 0;
  int max = 232;
};

/// How the governance protects a topic's samples on the wire; the first rule whose expression
/// matches a topic applies to it.
struct TopicProtection {
  std::string topic_expression;     ///< a topic name, or "*"
  std::string metadata_protection;  ///< NONE | SIGN | ENCRYPT: the submessage (SIGN: a GMAC over it, payload included)
  std::string data_protection;      ///< NONE | SIGN | ENCRYPT: the payload alone
  std::string why;                  ///< one line for people (a comment in the document)
};
/// The camera frames signed (integrity, no secrecy), then every other topic encrypted.
const std::vector<TopicProtection>& topic_protections();

/// The governance document: unauthenticated participants refused, join access control,
/// discovery and liveliness encrypted; every topic with read and write access control and
/// protected as topic_protections() says; no RTPS-message protection on top (each submessage is
/// protected by its topic's rule).
std::string governance_xml(const DomainRange& domains);

/// Validity of a permissions grant, as "YYYY-MM-DDThh:mm:ss" (UTC).
struct Validity {
  std::string not_before = "2026-01-01T00:00:00";
  std::string not_after = "2036-01-01T00:00:00";
};

/// The identity's permissions document: its publish and subscribe topics (plus the heartbeat) on
/// `domains`, everything else denied.
std::string permissions_xml(const Identity& identity, const DomainRange& domains, const Validity& validity,
                            const Subject& subject = {});

/// The security folder's layout (make-pki.sh writes it):
///   DIR/identity_ca.pem  DIR/permissions_ca.pem  DIR/governance.p7s  DIR/identity_crl.pem
///   DIR/identities/<identity>/{cert.pem,key.pem,permissions.p7s}
/// identity_crl.pem, the identity CA's revocation list (deploy/security/revoke.sh), is taken
/// when it exists: a participant then refuses revoked peers and cannot start with a revoked
/// certificate of its own. A folder without it (made before 2026-12-25) revokes nothing.
struct SecurityFiles {
  std::string identity_ca, permissions_ca, governance, identity_crl;
  std::string certificate, private_key, permissions;
};
SecurityFiles security_files(const std::string& dir, const std::string& identity);

}  // namespace airhockey::dds::access
