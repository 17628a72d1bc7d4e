// Placeholder translation unit until the renderer lands (issue 7).
namespace bvhfit {}
