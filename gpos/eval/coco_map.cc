// gpos/eval/coco_map.cc: a line-by-line port of pycocotools COCOeval (bbox): evaluateImg,
// accumulate, summarize. Comments name the Python statements each block mirrors.
#include "gpos/eval/coco_map.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <numeric>
#include <set>
#include <sstream>
#include <utility>

#include "gpos/eval/check.h"
#include "gpos/eval/numpy_compat.h"

namespace gpos::eval {
namespace {

constexpr int kNumIou = 10;
constexpr int kNumRec = 101;
constexpr int kNumArea = 4;
constexpr int kNumMaxDet = 3;
constexpr std::array<int, kNumMaxDet> kMaxDets = {1, 10, 100};
constexpr double kAreaRanges[kNumArea][2] = {
    {0.0, 1e10}, {0.0, 32.0 * 32.0}, {32.0 * 32.0, 96.0 * 96.0}, {96.0 * 96.0, 1e10}};
const char* const kAreaNames[kNumArea] = {"all", "small", "medium", "large"};
enum Area { kAll = 0, kSmall = 1, kMedium = 2, kLarge = 3 };
enum MaxDet { kMax1 = 0, kMax10 = 1, kMax100 = 2 };

// COCO xywh of a Box2d.
struct Xywh {
  double x, y, w, h;
};
Xywh ToXywh(const Box2d& b) { return {b.x0, b.y0, b.x1 - b.x0, b.y1 - b.y0}; }

// maskApi.c bbIou for one pair.
double BbIou(const Xywh& d, const Xywh& g, bool crowd) {
  const double w = std::fmin(d.w + d.x, g.w + g.x) - std::fmax(d.x, g.x);
  if (w <= 0) return 0.0;
  const double h = std::fmin(d.h + d.y, g.h + g.y) - std::fmax(d.y, g.y);
  if (h <= 0) return 0.0;
  const double inter = w * h;
  const double da = d.w * d.h;
  const double u = crowd ? da : da + g.w * g.h - inter;
  return inter / u;
}

// The boxes of one (category, image), _gts[img, cat] and _dts[img, cat].
struct Cell {
  std::vector<size_t> gt;    // indices into gts, input order
  std::vector<size_t> dt;    // indices into dets, sorted by score (stable), top 100
  std::vector<double> ious;  // dt.size() x gt.size(), row-major (computeIoU)
};

// evaluateImg output for one (category, area, image), with maxDet = 100.
struct EvalImg {
  std::vector<double> dt_scores;    // D, descending
  std::vector<uint8_t> dt_matched;  // T x D: dtm != 0
  std::vector<uint8_t> dt_ignore;   // T x D: dtIg
  int64_t num_not_ignored_gt = 0;   // count of gtIgnore == 0
};

Status CheckBox(const std::string& where, const Box2d& b) {
  if (!(std::isfinite(b.x0) && std::isfinite(b.y0) && std::isfinite(b.x1) && std::isfinite(b.y1))) {
    return InvalidArgumentError(where + ".box is not finite");
  }
  if (b.x1 < b.x0 || b.y1 < b.y0) {
    std::ostringstream os;
    os << where << ".box has negative width or height (" << b.width() << " x " << b.height() << ")";
    return InvalidArgumentError(os.str());
  }
  return OkStatus();
}

EvalImg EvaluateImg(const Cell& cell, const std::vector<GtBox>& gts,
                    const std::vector<DetBox>& dets, const std::vector<double>& iou_thrs,
                    const double area_rng[2]) {
  const size_t num_gt = cell.gt.size();
  const size_t num_dt = cell.dt.size();
  // g['_ignore'] = g['ignore'] or area outside aRng; gtind = argsort(_ignore, mergesort).
  std::vector<uint8_t> ignore(num_gt);
  for (size_t g = 0; g < num_gt; ++g) {
    const GtBox& gt = gts[cell.gt[g]];
    ignore[g] = gt.iscrowd || gt.area < area_rng[0] || gt.area > area_rng[1];
  }
  std::vector<size_t> gtind(num_gt);
  std::iota(gtind.begin(), gtind.end(), size_t{0});
  std::stable_sort(gtind.begin(), gtind.end(),
                   [&](size_t a, size_t b) { return ignore[a] < ignore[b]; });
  std::vector<uint8_t> gt_ig(num_gt), iscrowd(num_gt);
  for (size_t g = 0; g < num_gt; ++g) {
    gt_ig[g] = ignore[gtind[g]];
    iscrowd[g] = gts[cell.gt[gtind[g]]].iscrowd;
  }
  auto iou = [&](size_t d, size_t g) { return cell.ious[d * num_gt + gtind[g]]; };

  EvalImg e;
  e.dt_scores.resize(num_dt);
  for (size_t d = 0; d < num_dt; ++d) e.dt_scores[d] = dets[cell.dt[d]].score;
  e.dt_matched.assign(kNumIou * num_dt, 0);
  e.dt_ignore.assign(kNumIou * num_dt, 0);
  for (uint8_t ig : gt_ig) e.num_not_ignored_gt += ig == 0;

  if (num_gt > 0 && num_dt > 0) {  // `if not len(ious) == 0`
    std::vector<uint8_t> gtm(num_gt);
    for (int t = 0; t < kNumIou; ++t) {
      std::fill(gtm.begin(), gtm.end(), 0);
      for (size_t d = 0; d < num_dt; ++d) {
        double best = std::min(iou_thrs[t], 1 - 1e-10);
        int m = -1;
        for (size_t g = 0; g < num_gt; ++g) {
          if (gtm[g] && !iscrowd[g]) continue;                  // already matched, not crowd
          if (m > -1 && gt_ig[m] == 0 && gt_ig[g] == 1) break;  // on to ignored GTs: stop
          if (iou(d, g) < best) continue;
          best = iou(d, g);
          m = static_cast<int>(g);
        }
        if (m == -1) continue;
        e.dt_ignore[t * num_dt + d] = gt_ig[m];
        e.dt_matched[t * num_dt + d] = 1;
        gtm[m] = 1;
      }
    }
  }
  // dtIg |= (dtm == 0) & (det area outside aRng)
  for (size_t d = 0; d < num_dt; ++d) {
    const Xywh b = ToXywh(dets[cell.dt[d]].box);
    const double area = b.w * b.h;
    if (!(area < area_rng[0] || area > area_rng[1])) continue;
    for (int t = 0; t < kNumIou; ++t) {
      if (!e.dt_matched[t * num_dt + d]) e.dt_ignore[t * num_dt + d] = 1;
    }
  }
  return e;
}

}  // namespace

StatusOr<CocoStats> EvaluateCocoBoxes(const std::vector<GtBox>& gts,
                                      const std::vector<DetBox>& dets,
                                      std::optional<int> only_category) {
  CocoEvalOptions options;
  options.only_category = only_category;
  return EvaluateCocoBoxes(gts, dets, options);
}

StatusOr<CocoStats> EvaluateCocoBoxes(const std::vector<GtBox>& gts,
                                      const std::vector<DetBox>& dets,
                                      const CocoEvalOptions& options) {
  // ---- validation and the image / category sets (COCO.createIndex, loadRes, params)
  std::set<int64_t> images(options.image_ids.begin(), options.image_ids.end());
  for (size_t i = 0; i < gts.size(); ++i) {
    const std::string where = "gts[" + std::to_string(i) + "]";
    GPOS_RETURN_IF_ERROR(CheckBox(where, gts[i].box));
    if (!(std::isfinite(gts[i].area) && gts[i].area >= 0)) {
      return InvalidArgumentError(where + ".area must be finite and >= 0, got " +
                                  internal::FormatDouble(gts[i].area));
    }
    if (!options.image_ids.empty() && images.count(gts[i].image_id) == 0) {
      return InvalidArgumentError(where + ".image_id = " + std::to_string(gts[i].image_id) +
                                  " is not in options.image_ids");
    }
    if (options.image_ids.empty()) images.insert(gts[i].image_id);
  }
  for (size_t i = 0; i < dets.size(); ++i) {
    const std::string where = "dets[" + std::to_string(i) + "]";
    GPOS_RETURN_IF_ERROR(CheckBox(where, dets[i].box));
    GPOS_RETURN_IF_ERROR(internal::CheckFinite(where + ".score", dets[i].score));
    if (images.count(dets[i].image_id) == 0) {
      return InvalidArgumentError(where + ".image_id = " + std::to_string(dets[i].image_id) +
                                  " is not an image of the ground-truth set (" +
                                  (options.image_ids.empty()
                                       ? "no GT box on it; list every image in options.image_ids"
                                       : "not in options.image_ids") +
                                  ")");
    }
  }
  std::set<int> category_set;
  if (options.only_category) {
    category_set.insert(*options.only_category);
  } else {
    for (const GtBox& g : gts) category_set.insert(g.category_id);
  }
  const std::vector<int> categories(category_set.begin(), category_set.end());
  const int num_cat = static_cast<int>(categories.size());

  const std::vector<double> iou_thrs = internal::Linspace(0.5, 0.95, kNumIou);
  const std::vector<double> rec_thrs = internal::Linspace(0.0, 1.0, kNumRec);

  // ---- _prepare + computeIoU: cells keyed (category, image), so a category's cells iterate in
  // image id order (p.imgIds is sorted).
  std::map<std::pair<int, int64_t>, Cell> cells;
  for (size_t i = 0; i < gts.size(); ++i) {
    if (category_set.count(gts[i].category_id))
      cells[{gts[i].category_id, gts[i].image_id}].gt.push_back(i);
  }
  for (size_t i = 0; i < dets.size(); ++i) {
    if (category_set.count(dets[i].category_id))
      cells[{dets[i].category_id, dets[i].image_id}].dt.push_back(i);
  }
  for (auto& [key, cell] : cells) {
    std::stable_sort(cell.dt.begin(), cell.dt.end(),
                     [&](size_t a, size_t b) { return dets[a].score > dets[b].score; });
    if (cell.dt.size() > static_cast<size_t>(kMaxDets[kMax100])) cell.dt.resize(kMaxDets[kMax100]);
    cell.ious.resize(cell.dt.size() * cell.gt.size());
    for (size_t d = 0; d < cell.dt.size(); ++d) {
      const Xywh db = ToXywh(dets[cell.dt[d]].box);
      for (size_t g = 0; g < cell.gt.size(); ++g) {
        const GtBox& gt = gts[cell.gt[g]];
        cell.ious[d * cell.gt.size() + g] = BbIou(db, ToXywh(gt.box), gt.iscrowd);
      }
    }
  }

  // ---- evaluate + accumulate
  // precision[t][r][k][a][m] and recall[t][k][a][m], -1 where undefined.
  auto p_index = [&](int t, int r, int k, int a, int m) {
    return (((static_cast<size_t>(t) * kNumRec + r) * num_cat + k) * kNumArea + a) * kNumMaxDet + m;
  };
  auto r_index = [&](int t, int k, int a, int m) {
    return ((static_cast<size_t>(t) * num_cat + k) * kNumArea + a) * kNumMaxDet + m;
  };
  std::vector<double> precision(
      static_cast<size_t>(kNumIou) * kNumRec * num_cat * kNumArea * kNumMaxDet, -1.0);
  std::vector<double> recall(static_cast<size_t>(kNumIou) * num_cat * kNumArea * kNumMaxDet, -1.0);

  for (int k = 0; k < num_cat; ++k) {
    const auto first = cells.lower_bound({categories[k], INT64_MIN});
    const auto last = cells.upper_bound({categories[k], INT64_MAX});
    for (int a = 0; a < kNumArea; ++a) {
      std::vector<EvalImg> evals;
      for (auto it = first; it != last; ++it) {
        evals.push_back(EvaluateImg(it->second, gts, dets, iou_thrs, kAreaRanges[a]));
      }
      if (evals.empty()) continue;  // `if len(E) == 0: continue`
      int64_t npig = 0;
      for (const EvalImg& e : evals) npig += e.num_not_ignored_gt;
      if (npig == 0) continue;
      for (int m = 0; m < kNumMaxDet; ++m) {
        // Concatenate each image's first maxDet detections, then a stable sort by score.
        struct Ref {
          double score;
          const EvalImg* img;
          size_t d;
        };
        std::vector<Ref> refs;
        for (const EvalImg& e : evals) {
          const size_t n = std::min(e.dt_scores.size(), static_cast<size_t>(kMaxDets[m]));
          for (size_t d = 0; d < n; ++d) refs.push_back({e.dt_scores[d], &e, d});
        }
        std::stable_sort(refs.begin(), refs.end(),
                         [](const Ref& x, const Ref& y) { return x.score > y.score; });
        const size_t nd = refs.size();
        std::vector<double> rc(nd), pr(nd);
        for (int t = 0; t < kNumIou; ++t) {
          double tp = 0, fp = 0;
          for (size_t i = 0; i < nd; ++i) {
            const size_t num_dt = refs[i].img->dt_scores.size();
            const size_t at = static_cast<size_t>(t) * num_dt + refs[i].d;
            if (!refs[i].img->dt_ignore[at]) (refs[i].img->dt_matched[at] ? tp : fp) += 1;
            rc[i] = tp / static_cast<double>(npig);
            pr[i] = tp / (fp + tp + DBL_EPSILON);  // np.spacing(1)
          }
          recall[r_index(t, k, a, m)] = nd ? rc.back() : 0.0;
          for (size_t i = nd; i-- > 1;) pr[i - 1] = std::max(pr[i - 1], pr[i]);
          for (int r = 0; r < kNumRec; ++r) {
            const size_t pi = static_cast<size_t>(
                std::lower_bound(rc.begin(), rc.end(), rec_thrs[r]) - rc.begin());
            precision[p_index(t, r, k, a, m)] = pi < nd ? pr[pi] : 0.0;
          }
        }
      }
    }
  }

  // ---- summarize
  auto summarize_ap = [&](std::optional<int> t_only, int a, int m, std::optional<int> k_only) {
    double sum = 0;
    int64_t count = 0;
    for (int t = 0; t < kNumIou; ++t) {
      if (t_only && t != *t_only) continue;
      for (int r = 0; r < kNumRec; ++r) {
        for (int k = 0; k < num_cat; ++k) {
          if (k_only && k != *k_only) continue;
          const double v = precision[p_index(t, r, k, a, m)];
          if (v > -1) sum += v, ++count;
        }
      }
    }
    return count ? sum / static_cast<double>(count) : -1.0;
  };
  auto summarize_ar = [&](int a, int m, std::optional<int> k_only) {
    double sum = 0;
    int64_t count = 0;
    for (int t = 0; t < kNumIou; ++t) {
      for (int k = 0; k < num_cat; ++k) {
        if (k_only && k != *k_only) continue;
        const double v = recall[r_index(t, k, a, m)];
        if (v > -1) sum += v, ++count;
      }
    }
    return count ? sum / static_cast<double>(count) : -1.0;
  };
  constexpr int kIou50 = 0, kIou75 = 5;  // iouThrs[0] == .5, iouThrs[5] == .75 exactly
  CocoStats s;
  s.stats[0] = summarize_ap(std::nullopt, kAll, kMax100, std::nullopt);
  s.stats[1] = summarize_ap(kIou50, kAll, kMax100, std::nullopt);
  s.stats[2] = summarize_ap(kIou75, kAll, kMax100, std::nullopt);
  s.stats[3] = summarize_ap(std::nullopt, kSmall, kMax100, std::nullopt);
  s.stats[4] = summarize_ap(std::nullopt, kMedium, kMax100, std::nullopt);
  s.stats[5] = summarize_ap(std::nullopt, kLarge, kMax100, std::nullopt);
  s.stats[6] = summarize_ar(kAll, kMax1, std::nullopt);
  s.stats[7] = summarize_ar(kAll, kMax10, std::nullopt);
  s.stats[8] = summarize_ar(kAll, kMax100, std::nullopt);
  s.stats[9] = summarize_ar(kSmall, kMax100, std::nullopt);
  s.stats[10] = summarize_ar(kMedium, kMax100, std::nullopt);
  s.stats[11] = summarize_ar(kLarge, kMax100, std::nullopt);
  for (int k = 0; k < num_cat; ++k) {
    CategoryAp c;
    c.category_id = categories[k];
    c.ap50_95 = summarize_ap(std::nullopt, kAll, kMax100, k);
    c.ap50 = summarize_ap(kIou50, kAll, kMax100, k);
    c.ap75 = summarize_ap(kIou75, kAll, kMax100, k);
    c.ar100 = summarize_ar(kAll, kMax100, k);
    for (const GtBox& g : gts) c.num_gt += g.category_id == c.category_id && !g.iscrowd;
    s.per_category.push_back(c);
  }
  return s;
}

std::string FormatCocoStats(const CocoStats& s) {
  struct Line {
    bool ap;
    const char* iou;
    int area;
    int max_det;
  };
  const Line lines[12] = {{true, "0.50:0.95", kAll, 100},     {true, "0.50", kAll, 100},
                          {true, "0.75", kAll, 100},          {true, "0.50:0.95", kSmall, 100},
                          {true, "0.50:0.95", kMedium, 100},  {true, "0.50:0.95", kLarge, 100},
                          {false, "0.50:0.95", kAll, 1},      {false, "0.50:0.95", kAll, 10},
                          {false, "0.50:0.95", kAll, 100},    {false, "0.50:0.95", kSmall, 100},
                          {false, "0.50:0.95", kMedium, 100}, {false, "0.50:0.95", kLarge, 100}};
  std::string out;
  char buf[128];
  for (int i = 0; i < 12; ++i) {
    const Line& l = lines[i];
    std::snprintf(buf, sizeof(buf), " %-18s %s @[ IoU=%-9s | area=%6s | maxDets=%3d ] = %0.3f\n",
                  l.ap ? "Average Precision" : "Average Recall", l.ap ? "(AP)" : "(AR)", l.iou,
                  kAreaNames[l.area], l.max_det, s.stats[i]);
    out += buf;
  }
  return out;
}

}  // namespace gpos::eval
