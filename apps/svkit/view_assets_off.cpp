// viewer_assets() of a build without the viewer (cmake/viewer.cmake found no
// three.js in viewer/node_modules): `svkit view` says so and exits 3.
#include "view_assets.h"

namespace svkit::cli {

const ViewerAssets* viewer_assets() { return nullptr; }

}  // namespace svkit::cli
