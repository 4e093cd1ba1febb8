package org.flyaq.emfcheck;

import java.io.IOException;
import java.nio.file.Files;
import java.nio.file.Path;
import java.nio.file.Paths;
import java.util.ArrayList;
import java.util.Collection;
import java.util.List;
import java.util.Map;
import java.util.TreeSet;
import java.util.stream.Stream;

import org.eclipse.emf.common.util.BasicDiagnostic;
import org.eclipse.emf.common.util.Diagnostic;
import org.eclipse.emf.common.util.URI;
import org.eclipse.emf.ecore.EObject;
import org.eclipse.emf.ecore.EPackage;
import org.eclipse.emf.ecore.EStructuralFeature;
import org.eclipse.emf.ecore.resource.Resource;
import org.eclipse.emf.ecore.resource.ResourceSet;
import org.eclipse.emf.ecore.resource.impl.ResourceSetImpl;
import org.eclipse.emf.ecore.util.Diagnostician;
import org.eclipse.emf.ecore.util.EcoreUtil;
import org.eclipse.emf.ecore.xmi.impl.EcoreResourceFactoryImpl;
import org.eclipse.emf.ecore.xmi.impl.XMIResourceFactoryImpl;

/**
 * Loads every flyaq metamodel and model with Eclipse EMF, resolves all proxies and runs the Diagnostician.
 *
 * <p>Usage: {@code Main REPO [OUTPUT_DIR...]}. Metamodels are every {@code .ecore} below {@code REPO/metamodels},
 * {@code REPO/examples} and the output folders; models are every {@code REPO/examples/**}{@code /mission.xmi} and
 * every {@code .xmi} below the output folders. Prints one line per file ({@code OK} or {@code FAIL}) and exits 1 if
 * any file has an error or an unresolved reference. Each {@code trace.xmi} is also loaded alone in a fresh
 * ResourceSet: every href it holds must resolve, its sources into the {@code mission.xmi} beside it and its targets
 * into the {@code mission.qbl.xmi}.
 */
public final class Main {

    /** The file name of a transformation trace, whose cross-document references are checked on their own. */
    private static final String TRACE = "trace.xmi";

    private Main() {
    }

    public static void main(String[] args) throws IOException {
        if (args.length < 1) {
            System.err.println("usage: Main REPO [OUTPUT_DIR...]");
            System.exit(2);
        }
        Path repo = Paths.get(args[0]).toAbsolutePath().normalize();
        List<Path> ecores = new ArrayList<>();
        List<Path> models = new ArrayList<>();
        ecores.addAll(find(repo.resolve("metamodels"), ".ecore"));
        ecores.addAll(find(repo.resolve("examples"), ".ecore"));
        for (Path p : find(repo.resolve("examples"), ".xmi")) {
            if (p.getFileName().toString().equals("mission.xmi")) {
                models.add(p);
            }
        }
        for (int i = 1; i < args.length; i++) {
            Path out = Paths.get(args[i]).toAbsolutePath().normalize();
            ecores.addAll(find(out, ".ecore"));
            models.addAll(find(out, ".xmi"));
        }

        ResourceSet rs = new ResourceSetImpl();
        Map<String, Object> factories = rs.getResourceFactoryRegistry().getExtensionToFactoryMap();
        factories.put("ecore", new EcoreResourceFactoryImpl());
        factories.put("*", new XMIResourceFactoryImpl());

        int failures = 0;
        List<Resource> loaded = new ArrayList<>();
        // Metamodels first: register each package by its nsURI, and map the nsURI onto the file so that a reference
        // by nsURI (extensions: "http://flyaq.org/mml/1.0#//Task") and one by file path reach the same resource.
        for (Path p : ecores) {
            URI uri = URI.createFileURI(p.toString());
            try {
                Resource r = rs.getResource(uri, true);
                for (EObject root : r.getContents()) {
                    if (root instanceof EPackage pkg) {
                        rs.getPackageRegistry().put(pkg.getNsURI(), pkg);
                        rs.getURIConverter().getURIMap().put(URI.createURI(pkg.getNsURI()), uri);
                    }
                }
                loaded.add(r);
            } catch (RuntimeException e) {
                System.out.println("FAIL " + repo.relativize(p) + ": cannot load: " + oneLine(e));
                failures++;
            }
        }
        for (Path p : models) {
            try {
                loaded.add(rs.getResource(URI.createFileURI(p.toString()), true));
            } catch (RuntimeException e) {
                System.out.println("FAIL " + display(repo, p) + ": cannot load: " + oneLine(e));
                failures++;
            }
        }

        EcoreUtil.resolveAll(rs);
        Map<EObject, Collection<EStructuralFeature.Setting>> unresolved =
                EcoreUtil.UnresolvedProxyCrossReferencer.find(rs);

        for (Resource r : loaded) {
            String name = display(repo, Paths.get(r.getURI().toFileString()));
            List<String> problems = new ArrayList<>();
            for (Resource.Diagnostic d : r.getErrors()) {
                problems.add("load error: " + d.getMessage() + " (line " + d.getLine() + ")");
            }
            for (Map.Entry<EObject, Collection<EStructuralFeature.Setting>> e : unresolved.entrySet()) {
                for (EStructuralFeature.Setting s : e.getValue()) {
                    if (s.getEObject().eResource() == r) {
                        problems.add("unresolved reference " + s.getEStructuralFeature().getName() + " -> "
                                + EcoreUtil.getURI(e.getKey()));
                    }
                }
            }
            int objects = 0;
            for (EObject root : r.getContents()) {
                BasicDiagnostic diag = Diagnostician.INSTANCE.createDefaultDiagnostic(root);
                Diagnostician.INSTANCE.validate(root, diag, Diagnostician.INSTANCE.createDefaultContext());
                for (Diagnostic child : diag.getChildren()) {
                    if (child.getSeverity() >= Diagnostic.ERROR) {
                        problems.add("diagnostician: " + child.getMessage());
                    }
                }
                objects++;
                for (var it = root.eAllContents(); it.hasNext(); it.next()) {
                    objects++;
                }
            }
            if (problems.isEmpty()) {
                System.out.println("OK " + name + " (" + objects + " objects)");
            } else {
                failures++;
                for (String problem : new TreeSet<>(problems)) {
                    System.out.println("FAIL " + name + ": " + problem);
                }
            }
        }
        for (Path p : models) {
            if (p.getFileName().toString().equals(TRACE)) {
                failures += checkTrace(repo, p, rs);
            }
        }
        System.out.println((failures == 0 ? "all valid: " : failures + " file(s) failed of ") + loaded.size()
                + " loaded (" + ecores.size() + " metamodels, " + models.size() + " models)");
        System.exit(failures == 0 ? 0 : 1);
    }

    /**
     * Loads {@code trace} alone in a fresh ResourceSet (the metamodels of {@code metamodels} registered), resolves
     * every proxy with {@code EcoreUtil.resolveAll} and checks that each link's {@code sources} are elements of the
     * {@code mission.xmi} and its {@code targets} elements of the {@code mission.qbl.xmi} beside it. Prints one
     * {@code OK}/{@code FAIL} line per trace (every proxy left unresolved is an error); returns 1 on failure.
     */
    private static int checkTrace(Path repo, Path trace, ResourceSet metamodels) {
        ResourceSet rs = new ResourceSetImpl();
        rs.getResourceFactoryRegistry().getExtensionToFactoryMap().putAll(
                metamodels.getResourceFactoryRegistry().getExtensionToFactoryMap());
        rs.getPackageRegistry().putAll(metamodels.getPackageRegistry());
        rs.getURIConverter().getURIMap().putAll(metamodels.getURIConverter().getURIMap());
        String name = display(repo, trace) + " (trace)";
        List<String> problems = new ArrayList<>();
        Resource r;
        try {
            r = rs.getResource(URI.createFileURI(trace.toString()), true);
        } catch (RuntimeException e) {
            System.out.println("FAIL " + name + ": cannot load: " + oneLine(e));
            return 1;
        }
        EcoreUtil.resolveAll(rs);
        for (Resource other : rs.getResources()) {
            for (Resource.Diagnostic d : other.getErrors()) {
                problems.add("load error in " + other.getURI().lastSegment() + ": " + d.getMessage());
            }
        }
        for (Map.Entry<EObject, Collection<EStructuralFeature.Setting>> e
                : EcoreUtil.UnresolvedProxyCrossReferencer.find(rs).entrySet()) {
            for (EStructuralFeature.Setting s : e.getValue()) {
                problems.add("unresolved reference " + s.getEStructuralFeature().getName() + " -> "
                        + EcoreUtil.getURI(e.getKey()));
            }
        }
        URI mission = URI.createFileURI(trace.resolveSibling("mission.xmi").toString());
        URI qbl = URI.createFileURI(trace.resolveSibling("mission.qbl.xmi").toString());
        int links = 0;
        int references = 0;
        for (EObject root : r.getContents()) {
            for (var it = root.eAllContents(); it.hasNext();) {
                EObject link = it.next();
                links++;
                for (String feature : List.of("sources", "targets")) {
                    URI expected = feature.equals("sources") ? mission : qbl;
                    EStructuralFeature f = link.eClass().getEStructuralFeature(feature);
                    if (f == null) {
                        problems.add(link.eClass().getName() + " has no feature " + feature);
                        continue;
                    }
                    for (Object value : (List<?>) link.eGet(f, true)) {
                        EObject element = (EObject) value;
                        references++;
                        Resource in = element.eIsProxy() ? null : element.eResource();
                        if (in == null || !in.getURI().equals(expected)) {
                            problems.add(feature + " " + EcoreUtil.getURI(element) + " is not an element of "
                                    + expected.lastSegment());
                        }
                    }
                }
            }
        }
        if (problems.isEmpty()) {
            System.out.println("OK " + name + " (" + links + " links, " + references + " references resolved)");
            return 0;
        }
        for (String problem : new TreeSet<>(problems)) {
            System.out.println("FAIL " + name + ": " + problem);
        }
        return 1;
    }

    private static List<Path> find(Path root, String suffix) throws IOException {
        if (!Files.isDirectory(root)) {
            return List.of();
        }
        try (Stream<Path> s = Files.walk(root)) {
            return s.filter(Files::isRegularFile)
                    .filter(p -> p.getFileName().toString().endsWith(suffix))
                    .filter(p -> !p.toString().contains("/target/"))
                    .sorted()
                    .toList();
        }
    }

    private static String display(Path repo, Path p) {
        Path abs = p.toAbsolutePath().normalize();
        return abs.startsWith(repo) ? repo.relativize(abs).toString() : abs.toString();
    }

    private static String oneLine(Throwable e) {
        Throwable t = e;
        while (t.getCause() != null && t.getCause() != t) {
            t = t.getCause();
        }
        String msg = String.valueOf(t.getMessage());
        int nl = msg.indexOf('\n');
        return t.getClass().getSimpleName() + ": " + (nl >= 0 ? msg.substring(0, nl) : msg);
    }
}
