#pragma once
// The page `svkit view` writes, as the build embedded it (viewer/embed.mjs
// generates the definition from viewer/; see cmake/viewer.cmake).
#include <array>
#include <string>
#include <string_view>

namespace svkit::cli {

struct ViewerAssets {
  std::string_view three_version;  ///< the three.js package bundled into the script
  /// viewer/template.html cut at its three markers: the page is
  /// html[0] + title + html[1] + scene JSON + html[2] + script + html[3].
  std::array<std::string, 4> html;
  std::string script;  ///< three.js + OrbitControls + viewer.js, minified, one classic script
};

/// The embedded page; nullptr when svkit was built without the viewer
/// (three.js was not installed in viewer/node_modules at configure time).
[[nodiscard]] const ViewerAssets* viewer_assets();

}  // namespace svkit::cli
