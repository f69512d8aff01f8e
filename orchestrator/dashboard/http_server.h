// The HTTP and WebSocket server of `phevsim dashboard` (Boost.Beast on one Asio
// io_context, one thread): GET requests are answered by a handler; a WebSocket at
// /ws receives a greeting when it opens and then every broadcast, in order.
#pragma once

#include <boost/asio/io_context.hpp>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace phevsim::dashboard {

struct HttpResponse {
  unsigned status = 200;  // HTTP status code
  std::string content_type;
  std::string body;
};

// `target` is the request's path with its query ("/api/run?path=a%2Fb").
using HttpHandler = std::function<HttpResponse(const std::string& target)>;
// The first message of every WebSocket client (the state so far).
using Greeting = std::function<std::string()>;

class HttpServer {
 public:
  // Listens on address:port (port 0: a free port the system picks). Throws
  // Error(kConfig) naming the address and port when it cannot (not an address of
  // this host, port taken, no permission).
  HttpServer(boost::asio::io_context& io, const std::string& address, uint16_t port, HttpHandler handler,
             Greeting greeting);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  uint16_t port() const;
  // Sends `message` (text) to every open WebSocket. A client that has fallen more than
  // a bounded number of messages behind is closed (it reloads to catch up), so a slow
  // browser never grows the server's memory.
  void broadcast(const std::string& message);
  size_t clients() const;

  struct Impl;  // the Beast side, in http_server.cpp

 private:
  std::shared_ptr<Impl> impl_;
};

// The text of an URL query's parameter `name`, every occurrence in order, %-decoded
// ('+' is a space).
std::vector<std::string> query_values(const std::string& target, const std::string& name);
// The target's path without its query.
std::string path_of(const std::string& target);

}  // namespace phevsim::dashboard
