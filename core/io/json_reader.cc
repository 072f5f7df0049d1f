#include "core/io/json_reader.h"

#include <cmath>

namespace lyap {

using nlohmann::json;

json ToJson(const Vec& v) {
  json out = json::array();
  for (double x : v) out.push_back(x);
  return out;
}

json ToJson(const Mat& M) {
  json out = json::array();
  for (long i = 0; i < M.rows(); ++i) out.push_back(ToJson(Vec(M.row(i).transpose())));
  return out;
}

Box ReadBox(const JsonReader& r, int dim) {
  Box b{r.at("lo").vector(dim), r.at("hi").vector(dim)};
  return b;
}

json BoxToJson(const Box& b) { return {{"lo", ToJson(b.lo)}, {"hi", ToJson(b.hi)}}; }

json LayersToJson(const Mlp& phi) {
  json layers = json::array();
  for (const auto& L : phi.layers())
    layers.push_back(
        {{"weights", ToJson(L.W)}, {"bias", ToJson(L.b)}, {"activation", ToString(L.activation)}});
  return layers;
}

Mlp ReadLayers(const JsonReader& layers, int n) {
  if (!layers.raw().is_array() || layers.raw().empty()) layers.fail("must be a non-empty array");
  std::vector<DenseLayer> net;
  long in = n;
  for (size_t l = 0; l < layers.raw().size(); ++l) {
    const JsonReader L(layers.raw()[l], StrCat(layers.path(), "[", l, "]"));
    DenseLayer layer;
    layer.b = L.at("bias").vector();
    layer.W = L.at("weights").matrix(layer.b.size(), in);
    layer.activation =
        L.has("activation") ? ActivationFromString(L.at("activation").string()) : Activation::kTanh;
    in = layer.W.rows();
    net.push_back(std::move(layer));
  }
  return Mlp(std::move(net));
}

}  // namespace lyap
