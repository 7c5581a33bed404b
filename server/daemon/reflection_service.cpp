#include "reflection_service.h"

#include <algorithm>
#include <string_view>
#include <utility>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>

#include "auth.h"

namespace vortexd::daemon {

namespace {

using google::protobuf::DescriptorPool;
using google::protobuf::FileDescriptor;
using grpc::reflection::v1alpha::ServerReflectionRequest;
using grpc::reflection::v1alpha::ServerReflectionResponse;

constexpr int kNotFound = 5;         // grpc::StatusCode::NOT_FOUND
constexpr int kInvalidArgument = 3;  // grpc::StatusCode::INVALID_ARGUMENT

/// A client's name in a message, cut to a sane length (a request may be megabytes long).
std::string shown(const std::string& name) {
  constexpr std::size_t kMax = 256;
  return name.size() <= kMax ? name : name.substr(0, kMax) + "...";
}

void error(ServerReflectionResponse* response, int code, std::string message) {
  response->mutable_error_response()->set_error_code(code);
  response->mutable_error_response()->set_error_message(std::move(message));
}

/// `file` and what it imports, transitively, skipping the files in `sent` (and adding them).
void add_file(const FileDescriptor* file, ServerReflectionResponse* response,
              std::vector<std::string>& sent) {
  std::vector<const FileDescriptor*> todo{file};
  while (!todo.empty()) {
    const FileDescriptor* f = todo.back();
    todo.pop_back();
    if (std::find(sent.begin(), sent.end(), f->name()) != sent.end()) continue;
    sent.push_back(f->name());
    google::protobuf::FileDescriptorProto proto;
    f->CopyTo(&proto);
    proto.SerializeToString(
        response->mutable_file_descriptor_response()->add_file_descriptor_proto());
    for (int i = 0; i < f->dependency_count(); ++i) todo.push_back(f->dependency(i));
  }
}

/// The file that defines `symbol`: a type, a service, an enum, a method or a field.
const FileDescriptor* file_of_symbol(const std::string& symbol) {
  const DescriptorPool* pool = DescriptorPool::generated_pool();
  if (const auto* m = pool->FindMessageTypeByName(symbol)) return m->file();
  if (const auto* s = pool->FindServiceByName(symbol)) return s->file();
  if (const auto* e = pool->FindEnumTypeByName(symbol)) return e->file();
  if (const auto* m = pool->FindMethodByName(symbol)) return m->service()->file();
  if (const auto* f = pool->FindFieldByName(symbol)) return f->file();
  if (const auto* x = pool->FindExtensionByName(symbol)) return x->file();
  if (const auto* v = pool->FindEnumValueByName(symbol)) return v->type()->file();
  return nullptr;
}

class Reactor final
    : public grpc::ServerBidiReactor<ServerReflectionRequest, ServerReflectionResponse> {
 public:
  Reactor(const ReflectionService& service, grpc::CallbackServerContext* context)
      : service_(service) {
    const std::string refused = service_.auth_error(*context);
    if (!refused.empty()) {
      Finish(grpc::Status(grpc::StatusCode::UNAUTHENTICATED, refused));
      return;
    }
    StartRead(&request_);
  }
  void OnReadDone(bool ok) override {
    if (!ok) {  // the client half-closed (or the call ended)
      Finish(grpc::Status::OK);
      return;
    }
    response_.Clear();
    service_.answer(request_, &response_, sent_);
    StartWrite(&response_);
  }
  void OnWriteDone(bool ok) override {
    if (!ok) {
      Finish(grpc::Status(grpc::StatusCode::CANCELLED, "the reflection stream was closed"));
      return;
    }
    StartRead(&request_);
  }
  void OnDone() override { delete this; }

 private:
  const ReflectionService& service_;
  ServerReflectionRequest request_;
  ServerReflectionResponse response_;
  std::vector<std::string> sent_;
};

}  // namespace

ReflectionService::ReflectionService(std::vector<std::string> services, const TokenTable* tokens)
    : services_(std::move(services)), tokens_(tokens) {
  std::sort(services_.begin(), services_.end());
}

std::string ReflectionService::auth_error(const grpc::CallbackServerContext& context) const {
  if (!tokens_) return {};
  const auto range = context.client_metadata().equal_range("authorization");
  std::vector<std::string_view> values;
  for (auto it = range.first; it != range.second; ++it)
    values.emplace_back(it->second.data(), it->second.size());
  std::string message;
  if (owner_of_call(*tokens_, values, &message)) return {};
  return message;
}

grpc::ServerBidiReactor<ServerReflectionRequest, ServerReflectionResponse>*
ReflectionService::ServerReflectionInfo(grpc::CallbackServerContext* context) {
  return new Reactor(*this, context);
}

void ReflectionService::answer(const ServerReflectionRequest& request,
                               ServerReflectionResponse* response,
                               std::vector<std::string>& sent) const {
  response->set_valid_host(request.host());
  *response->mutable_original_request() = request;
  const DescriptorPool* pool = DescriptorPool::generated_pool();
  switch (request.message_request_case()) {
    case ServerReflectionRequest::kListServices:
      for (const std::string& name : services_)
        response->mutable_list_services_response()->add_service()->set_name(name);
      return;
    case ServerReflectionRequest::kFileByFilename:
      if (const FileDescriptor* f = pool->FindFileByName(request.file_by_filename()))
        add_file(f, response, sent);
      else error(response, kNotFound, "no file named '" + shown(request.file_by_filename()) + "'");
      return;
    case ServerReflectionRequest::kFileContainingSymbol:
      if (const FileDescriptor* f = file_of_symbol(request.file_containing_symbol()))
        add_file(f, response, sent);
      else
        error(response, kNotFound,
              "no symbol named '" + shown(request.file_containing_symbol()) + "'");
      return;
    case ServerReflectionRequest::kFileContainingExtension: {
      const auto& x = request.file_containing_extension();
      const auto* type = pool->FindMessageTypeByName(x.containing_type());
      const auto* field = type ? pool->FindExtensionByNumber(type, x.extension_number()) : nullptr;
      if (field) add_file(field->file(), response, sent);
      else
        error(response, kNotFound,
              "no extension " + std::to_string(x.extension_number()) + " of '" +
                  shown(x.containing_type()) + "'");
      return;
    }
    case ServerReflectionRequest::kAllExtensionNumbersOfType: {
      const auto* type = pool->FindMessageTypeByName(request.all_extension_numbers_of_type());
      if (!type) {
        error(response, kNotFound,
              "no message type named '" + shown(request.all_extension_numbers_of_type()) + "'");
        return;
      }
      std::vector<const google::protobuf::FieldDescriptor*> extensions;
      pool->FindAllExtensions(type, &extensions);
      auto* numbers = response->mutable_all_extension_numbers_response();
      numbers->set_base_type_name(type->full_name());
      for (const auto* e : extensions) numbers->add_extension_number(e->number());
      return;
    }
    case ServerReflectionRequest::MESSAGE_REQUEST_NOT_SET: break;
  }
  error(response, kInvalidArgument, "the request names no reflection query");
}

}  // namespace vortexd::daemon
